"""``facevalue baselines`` as a user runs it: a real subprocess, a real
process pool, real files. The tabular agents only (tiny users and episodes);
the SB3 agents' own test is tests/engine/experiments/test_baselines.py's."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from facevalue.engine.experiments.baselines import SB3_AGENTS, TABULAR, extra_installed

TINY = ("--users", "2", "--episodes", "2", "--grips", "2", "--max-steps", "40")


def run_cli(*args, cwd=None):
    env = {**os.environ, "COLUMNS": "150"}
    return subprocess.run([sys.executable, "-m", "facevalue.tui.cli", "baselines", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, stdin=subprocess.DEVNULL, timeout=300)


def test_a_table_per_population_and_the_files_once_unless_forced(tmp_path):
    result = run_cli(*TINY, "--agents", ",".join(TABULAR), "--population", "default,slow", "--workers", "2",
                     "--out", "out", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    for population in ("default", "slow"):
        assert f"baselines: {population}" in result.stdout
    assert result.stdout.count("face-sarsa") >= 2 and "oracle (calibration)" in result.stdout
    assert "12 sessions in" in result.stdout and "wrote 6 files in out" in result.stdout
    assert "skipped" not in result.stderr  # only the tabular agents were asked for
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["baselines-default.csv", "baselines-default.md",
                                                    "baselines-slow.csv", "baselines-slow.md", "baselines.json",
                                                    "baselines.png"]
    again = run_cli(*TINY, "--agents", "task-sarsa", "--out", "out", cwd=tmp_path)
    assert again.returncode == 2 and again.stderr.strip() == (
        "facevalue: --out out: holds an earlier leaderboard (baselines.json); expected a new folder, or --force "
        "to replace it")
    forced = run_cli(*TINY, "--agents", "task-sarsa", "--out", "out", "--force", "--json", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    data = json.loads(forced.stdout)  # nothing but the JSON
    assert data["agents"] == ["face-sarsa", "task-sarsa"] == list(data["boards"][0]["agents"])
    assert json.loads((out / "baselines.json").read_text()) == data


@pytest.mark.skipif(extra_installed(), reason="the [baselines] extra is installed: nothing is skipped")
def test_without_the_extra_it_runs_the_tabular_agents_and_says_in_one_line_what_it_skipped(tmp_path):
    result = run_cli(*TINY, "--users", "1", "--workers", "1", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    (line,) = [line for line in result.stderr.splitlines() if "skipped" in line]
    assert line == (f"skipped {', '.join(SB3_AGENTS)}: the [baselines] extra is not installed "
                    "(pip install torch==2.13.0 && pip install -e '.[baselines]')")
    assert "3 sessions in" in result.stdout and "task-sarsa" in result.stdout
    named = run_cli(*TINY, "--agents", "face-sarsa,ppo", cwd=tmp_path)
    assert named.returncode == 2 and named.stderr.startswith("facevalue: --agents face-sarsa,ppo: ppo needs the "
                                                             "[baselines] extra")


@pytest.mark.parametrize(("args", "message"), [
    (("--agents", "face-sarsa,sac"), "facevalue: --agents sac: unknown agent; expected face-sarsa, task-sarsa, oracle, "
                                     "maskable-ppo, ppo, dqn, a2c (several separated by commas) or all"),
    (("--population", "nobody"), "facevalue: --population: unknown population 'nobody': expected one of default, "),
    (("--variant", "best"), "facevalue: --variant: unknown variant 'best'"),
    (("--grips", "12"), "facevalue: --grips 12: expected a whole number from 1 to 9"),
    (("--users", "0"), "facevalue: --users 0: expected a whole number from 1 to 10000"),
])
def test_bad_input_is_one_line_naming_the_value_and_what_was_expected(tmp_path, args, message):
    result = run_cli(*args, cwd=tmp_path)
    assert result.returncode == 2 and result.stdout == ""
    (line,) = result.stderr.splitlines()
    assert line.startswith(message), line
    assert not list(tmp_path.iterdir())
