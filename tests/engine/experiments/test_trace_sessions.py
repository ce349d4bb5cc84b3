"""docs/examples/trace_sessions.py, which the traces of docs/results/presses.md
and actor-critic.md come from: it runs the pilot's own sessions, and its
counts add up."""

import json
import subprocess
import sys
from pathlib import Path

from facevalue.engine.experiments.jobs import Job, session_job
from facevalue.engine.experiments.setting import Setting
from facevalue.engine.learning.variants import variant

EXAMPLE = Path(__file__).resolve().parents[3] / "docs/examples/trace_sessions.py"
EPISODES = 3


def test_the_trace_is_the_pilots_sessions_and_its_counts_add_up(tmp_path):
    out = tmp_path / "trace.json"
    subprocess.run([sys.executable, str(EXAMPLE), "--population", "quick", "--grips", "2", "--seeds", "3",
                    "--users", "2", "--episodes", str(EPISODES), "--workers", "1", "--json", str(out),
                    "--run", "tuned=face-sarsa", "--run", "nowait=face-sarsa:wait_steps=0"],
                   check=True, capture_output=True, timeout=120)
    sessions = json.loads(out.read_text())["sessions"]
    assert sorted(sessions) == ["nowait/3/0", "nowait/3/1", "tuned/3/0", "tuned/3/1"]
    for user in (0, 1):
        pilot = session_job(Job(Setting("infinite", 2, None), "face-sarsa", user, EPISODES, 3, "quick", "tuned",
                                variant("tuned", "face-sarsa")))
        rows = sessions[f"tuned/3/{user}"]
        assert [r["steps"] for r in rows] == pilot.steps and [r["presses"] for r in rows] == pilot.presses
    for label, rows in sessions.items():
        assert len(rows) == EPISODES
        for r in rows:
            assert r["station"] + r["away"] == r["steps"]
            assert 0 <= r["forced"] <= r["station"] and r["changes"] <= r["station"]
        if label.startswith("nowait"):
            assert all(r["forced"] == 0 and r["wait"] == 0 for r in rows)
    # the tuned agent's first episode waits its prior four steps after each change, and is made to
    assert sessions["tuned/3/0"][0]["wait"] == 4 and sum(r["forced"] for r in sessions["tuned/3/0"]) > 0


def test_a_malformed_run_is_refused_naming_it():
    result = subprocess.run([sys.executable, str(EXAMPLE), "--run", "face-sarsa"], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2 and "--run 'face-sarsa': expected LABEL=AGENT" in result.stderr
