"""facevalue bench tracker --modalities LIST --json: the camera worker's ms a
frame for those modalities, run for real (a real subprocess, the installed
bundles, the astronaut), and its one-line refusal of an unknown modality."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.engine.face_fixtures import bundle  # noqa: F401 - a fixture
from tests.engine.sensor.bundle_fixtures import attention_bundle, pose_bundle  # noqa: F401 - fixtures


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "facevalue.tui.cli", *args], capture_output=True, text=True, timeout=300)


def test_bench_tracker_times_the_worker_for_the_asked_modalities(attention_bundle, pose_bundle):  # noqa: F811
    result = run_cli("bench", "tracker", "--modalities", "pose,gaze", "--frames", "5", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["modalities"] == ["face", "gaze", "pose"]  # the registry's order; the 68 points always
    assert data["bundles"] == ["attention", "pose"] and data["frames"] == 5
    assert data["median_ms"] > 0 and data["p95_ms"] >= data["median_ms"]
    assert set(data["readers_median_ms"]) == {"gaze", "pose"} and 0 < data["face_landmarker_median_ms"] < data["median_ms"]
    assert data["sensed"] == {"face": 1.0, "gaze": 1.0, "pose": 1.0}
    assert data["machine"]["cpus"] >= 1 and "load_1min" in data["machine"]
    # pose is held between its runs (one 30 fps frame in three: frames 0 and 3 of 5); the
    # mean, median and p95 are over every frame, and each reader says how often it ran
    assert data["body_period_s"] == 0.1 and data["held"] == ["pose"]
    assert data["readers_ran"] == {"gaze": 1.0, "pose": 0.4} and data["mean_ms"] > 0
    assert data["readers_mean_ms"]["pose"] < data["readers_median_ms"]["pose"]
    every = json.loads(run_cli("bench", "tracker", "--modalities", "pose", "--frames", "3", "--body-period", "0",
                               "--json").stdout)
    assert every["held"] == [] and every["readers_ran"] == {"pose": 1.0}


def test_body_period_needs_modalities():
    result = run_cli("bench", "tracker", "--body-period", "0.2", "--json")
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.strip() == "facevalue: --body-period: only with --modalities (the camera worker's readers)"


def test_an_unknown_modality_is_refused_in_one_line():
    result = run_cli("bench", "tracker", "--modalities", "face,smell", "--json")
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.strip().splitlines() == [
        "facevalue: --modalities face,smell: unknown modality 'smell': expected a comma-separated list of "
        "face, head, gaze, motion, pose, hands"]
