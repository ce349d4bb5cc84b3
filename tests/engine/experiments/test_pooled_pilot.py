"""docs/examples/pooled_pilot.py, which docs/results/presses.md's figures come
from: its totals are the pilot's own sessions, paired user by user over seeds."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy import stats

from facevalue.engine.experiments.jobs import Job, session_job
from facevalue.engine.experiments.setting import Setting
from facevalue.engine.learning.variants import variant

EXAMPLE = Path(__file__).resolve().parents[3] / "docs/examples/pooled_pilot.py"
#: Episodes a session: fewer than the example's 15, the pairing is the same.
EPISODES = 5


def test_the_pooled_pilot_pairs_the_pilots_own_sessions(tmp_path):
    out = tmp_path / "pooled.json"
    command = [sys.executable, str(EXAMPLE), "--seeds", "3-4", "--users", "1", "--grips", "2",
               "--population", "quick", "--workers", "1", "--episodes", str(EPISODES), "--json", str(out),
               "--cache", str(tmp_path / "cache")]
    subprocess.run(command, check=True, capture_output=True, timeout=120)
    rows = {row["population"]: row for row in json.loads(out.read_text())["rows"]}
    totals = {agent: [session_job(Job(Setting("infinite", 2, None), agent, 0, EPISODES, seed, "quick", "tuned",
                                      variant("tuned", agent))) for seed in (3, 4)]
              for agent in ("face-sarsa", "task-sarsa")}
    steps = {agent: np.array([sum(r.steps) for r in runs], float) for agent, runs in totals.items()}
    assert rows["quick"]["users"] == 2
    assert rows["quick"]["face_steps"] == steps["face-sarsa"].mean()
    assert rows["quick"]["task_steps"] == steps["task-sarsa"].mean()
    assert rows["quick"]["p_steps"] == stats.ttest_rel(steps["face-sarsa"], steps["task-sarsa"]).pvalue
    # the second run reads every session from the cache, and says the same
    again = subprocess.run(command, check=True, capture_output=True, text=True, timeout=120).stdout
    assert json.loads(out.read_text())["rows"] == list(rows.values()) and "quick" in again


def test_the_cache_is_keyed_by_the_agents_settings_not_the_variants_name():
    # a variant file edited under the same name must not be read from an older cache
    import importlib.util
    from dataclasses import replace

    spec = importlib.util.spec_from_file_location("pooled_pilot", EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    config = variant("tuned", "face-ac")
    key = example.cache_key("face-ac", config, "landmarks", 15, "actor-critic", "abc")
    assert key == example.cache_key("face-ac", variant("tuned", "face-ac"), "landmarks", 15, "actor-critic", "abc")
    edited = replace(config, actor_critic=replace(config.actor_critic, actor_input="state"))
    assert key != example.cache_key("face-ac", edited, "landmarks", 15, "actor-critic", "abc")
