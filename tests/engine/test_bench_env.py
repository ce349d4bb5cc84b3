"""``facevalue bench env`` times the single env and both vector envs on the same actions."""

import json
import subprocess
import sys

from facevalue.engine.bench.env import bench_env


def test_it_measures_each_and_the_native_envs_ratios():
    result = bench_env(steps=64, envs=8, repeats=1)
    rates = [result[f"{name}_steps_per_second"] for name in ("single", "sync_vector", "native_vector")]
    assert all(rate > 0 for rate in rates) and result["envs"] == 8
    # the ratios are of the unrounded rates, to two places: within 0.01 of those of the rounded ones
    assert abs(result["native_over_single"] - rates[2] / rates[0]) <= 0.01
    assert abs(result["native_over_sync"] - rates[2] / rates[1]) <= 0.01


def test_the_command_prints_json_and_refuses_fewer_steps_than_envs():
    done = subprocess.run([sys.executable, "-m", "facevalue", "bench", "env", "--json", "--steps", "40", "--envs", "4",
                           "--repeats", "1"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["target_native_over_single"] == 10
    refused = subprocess.run([sys.executable, "-m", "facevalue", "bench", "env", "--steps", "3", "--envs", "4"],
                             capture_output=True, text=True)
    assert refused.returncode != 0 and "--steps 3: expected at least 4 (--envs: a vector step's worth)" in refused.stderr
