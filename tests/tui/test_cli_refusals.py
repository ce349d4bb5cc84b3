"""What the command line refuses up front, in one line, rather than after
work or with a traceback: real subprocesses on real files."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from facevalue.tui import cli

LONG = "x" * 300  # past any file system's 255-byte name


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "facevalue.tui.cli", *args], capture_output=True, text=True, cwd=cwd)


def one_line(result) -> str:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("facevalue: "), result.stderr
    return lines[0]


@pytest.fixture
def photo(tmp_path) -> Path:
    import cv2

    path = tmp_path / "copy.png"
    cv2.imwrite(str(path), np.full((40, 40, 3), 128, np.uint8))
    return path


def test_draw_never_writes_over_the_input(photo):
    before = photo.read_bytes()
    for same in (str(photo), str(photo.parent / "." / photo.name)):
        assert "is the input; expected another file" in one_line(run_cli("landmarks", str(photo), "--draw", same))
    assert photo.read_bytes() == before


@pytest.mark.parametrize("draw, said", [("out.xyz", "--draw out.xyz: .xyz is not an image format; expected one of .png"),
                                        ("out", "--draw out: no suffix is not an image format"),
                                        (".", "--draw .: is a folder; expected an image file to write"),
                                        # it found and printed the 68 points first, then failed to write
                                        ("/nonexistent/x.png", "--draw /nonexistent/x.png: no folder '/nonexistent' "
                                         "to write it in")])
def test_draw_where_no_image_can_go_is_refused_before_the_tracker_runs(photo, draw, said):
    assert said in one_line(run_cli("landmarks", str(photo), "--draw", draw, cwd=photo.parent))


@pytest.mark.parametrize("args", [("report", f"{LONG}.jsonl"), ("landmarks", f"{LONG}.png"),
                                  ("landmarks", "PHOTO", "--draw", f"{LONG}.png")])
def test_a_file_name_too_long_is_one_line_naming_it(photo, args):
    args = [str(photo) if a == "PHOTO" else a for a in args]
    line = one_line(run_cli(*args))
    assert line.endswith("characters): File name too long") and "…" in line  # named, shortened


def test_report_on_a_folder_it_may_not_read_is_one_line(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "locked"
    folder.mkdir()

    def refused(self, pattern):  # what an unreadable folder gives (root reads any, so it is simulated)
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "glob", refused)
    assert cli.main(["report", str(folder)]) == 2
    assert capsys.readouterr().err.strip() == f"facevalue: {folder}: Permission denied"


def test_report_on_a_results_json_missing_keys_names_it(tmp_path):
    (tmp_path / "results.json").write_text(json.dumps({"format": "facevalue-pilot/1", "experiment": "infinite"}))
    line = one_line(run_cli("report", str(tmp_path), "--no-plot"))
    assert line == f"facevalue: {tmp_path / 'results.json'}: version: missing; expected a string"


def test_pilot_refuses_a_sessions_dir_it_cannot_make_before_the_run(tmp_path):
    (tmp_path / "file").write_text("")
    result = run_cli("pilot", "infinite", "--users", "1", "--episodes", "1", "--grips", "2", "--record",
                     "--sessions-dir", str(tmp_path / "file" / "records"))
    assert "--sessions-dir" in one_line(result) and "cannot make this folder" in result.stderr
    assert "sessions" not in result.stdout and "━" not in result.stderr  # no progress bar: nothing ran


def test_a_set_the_agent_refuses_is_one_line_before_any_worker_starts(tmp_path):
    """pilot infinite --set face.tiling=points (tuned reads the face's expression coordinates) ended in a
    worker's traceback after the pool had started."""
    result = run_cli("pilot", "infinite", "--set", "face.tiling=points", "--workers", "2", cwd=tmp_path)
    assert one_line(result).startswith("facevalue: --set face.tiling=points: face-sarsa: adapt_to_face reads the "
                                       "face's expression coordinates: it needs face.tiling=pca")
    assert "━" not in result.stderr and result.stdout == ""  # no progress bar: nothing ran


@pytest.mark.parametrize("args, option, low, high", [
    (("pilot", "infinite", "--users", "99999999999999999999"), "--users", 1, 10_000),
    (("pilot", "infinite", "--episodes", "99999999"), "--episodes", 1, 10_000),
    (("pilot", "infinite", "--workers", "0"), "--workers", 1, 512),
    (("run", "--episodes", "99999999999999999999"), "--episodes", 1, 10_000),
    (("sweep", "spec.toml", "--trials", "0"), "--trials", 1, 10_000),
    (("sweep", "spec.toml", "--workers", "1000"), "--workers", 1, 512),
    (("run", "--grips", "12"), "--grips", 1, 9),
    (("bench", "learner", "--grips", "0"), "--grips", 1, 9),
    (("bench", "tracker", "--frames", "0"), "--frames", 1, 100_000),
    (("bench", "tracker", "--detect-frames", "999999999"), "--detect-frames", 1, 100_000),
    (("bench", "sensor", "--frames", "10"), "--frames", 50, 100_000),  # a command's own, narrower range
    (("bench", "env", "--repeats", "0"), "--repeats", 1, 1_000),
    (("bench", "pilot", "--repeats", "99999"), "--repeats", 1, 1_000),
])
def test_counts_out_of_their_range_are_refused_as_the_command_line_is_read(capsys, args, option, low, high):
    """pilot --users 99999999999999999999 grew to 1.5 GB; run --episodes 99999999999999999999 crashed its plot."""
    from facevalue.tui.cli import main

    assert main(list(args)) == 2
    err = capsys.readouterr().err
    assert err == f"facevalue: {option} {args[-1]}: expected a whole number from {low} to {high}\n", err


def test_each_count_option_says_its_range_in_its_help(capsys):
    from facevalue.tui.cli import main

    for command, options in ((["pilot"], ("--users", "--episodes", "--workers")), (["run"], ("--episodes", "--grips")),
                             (["sweep"], ("--trials", "--workers")), (["bench", "learner"], ("--grips",)),
                             (["bench", "tracker"], ("--frames", "--detect-frames")),
                             (["bench", "sensor"], ("--frames", "--users", "--repeats")),
                             (["bench", "pilot"], ("--users", "--grips", "--episodes", "--repeats")),
                             (["bench", "env"], ("--repeats",))):
        with pytest.raises(SystemExit):
            main([*command, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        for option in options:
            assert re.search(rf"{option} N (?:(?! --).)*?\d+ to \d+ \(default", text), (command, option)
        if command == ["bench", "sensor"]:  # its own ranges
            assert "--frames N frames rendered and timed per photo, 50 to 100000 (default 500)" in text


def test_every_count_out_of_range_is_said_at_once(capsys):
    """bench sensor refused --frames 10, then --users 1, then --repeats 1: a run each, their minimums in no help."""
    from facevalue.tui.cli import main

    assert main(["bench", "sensor", "--frames", "10", "--users", "1", "--repeats", "1"]) == 2
    assert capsys.readouterr().err == ("facevalue: --users 1: expected a whole number from 2 to 10000; --frames 10: "
                                       "expected a whole number from 50 to 100000; --repeats 1: expected a whole "
                                       "number from 2 to 1000\n")
    assert main(["bench", "pilot", "--workers", "1,600"]) == 2  # each number of a list
    assert capsys.readouterr().err == "facevalue: --workers 1,600: expected whole numbers from 1 to 512\n"


# --- what the system refuses: files it may not read, a reader that left -----------------------


@pytest.fixture
def unreadable(tmp_path_factory):
    """A folder and how to run the command line in it as a user its 0000
    files and folders refuse: root reads any file, so as root the command
    runs as nobody (65534), in a folder nobody may enter."""
    import tempfile

    import shutil

    root = os.geteuid() == 0
    if root and not shutil.which("setpriv"):
        pytest.skip("root reads any file, and there is no setpriv (util-linux) to run as another user")
    folder = Path(tempfile.mkdtemp(dir="/tmp" if root else None))  # not under pytest's 0700 folder
    folder.chmod(0o755)
    nobody = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"] if root else []

    def run(*args):
        return subprocess.run([*nobody, sys.executable, "-m", "facevalue.tui.cli", *args], capture_output=True,
                              text=True, cwd=folder, env={**os.environ, "MPLCONFIGDIR": str(folder)})

    yield folder, run
    for path in folder.rglob("*"):
        path.chmod(0o700)
    shutil.rmtree(folder)


def lock(path: Path) -> Path:
    path.chmod(0)
    return path


@pytest.mark.parametrize("made, locked, said", [
    ("locked.jsonl", "locked.jsonl", "locked.jsonl: Permission denied"),  # was [Errno 13] Permission denied: '…'
    ("locked/results.json", "locked", "locked: Permission denied"),  # was locked/results.json: …
    ("locked/a.jsonl", "locked", "locked: Permission denied"),
    ("out/results.json", "out/results.json", "out/results.json: Permission denied"),  # in a folder it may read
])
def test_report_on_what_it_may_not_read_names_it_in_words(unreadable, made, locked, said):
    folder, run = unreadable
    (folder / made).parent.mkdir(exist_ok=True)
    (folder / made).write_text("{}\n")
    lock(folder / locked)
    assert one_line(run("report", made.partition("/")[0], "--no-plot")) == f"facevalue: {said}"


@pytest.fixture(scope="module")
def record(tmp_path_factory) -> Path:
    """A short simulated session's record."""
    from facevalue.engine.run.live_config import Parts, RunConfig
    from facevalue.tui.live_run import LiveRun
    from tests.tui.conftest import ScriptedAgent

    folder = tmp_path_factory.mktemp("record")
    config = RunConfig(user="simulated", episodes=2, seed=0, sessions_dir=str(folder))
    parts = Parts(agent=ScriptedAgent(config.task), agent_name="scripted", blind=False, rng=np.random.default_rng(0))
    live = LiveRun(config, parts, record_name="run.jsonl", clock=lambda: 1_800_000_000.0)
    live.run_headless()
    return live.record_path


@pytest.mark.parametrize("args", [("report", "RECORD", "--json"), ("report", "RECORD", "--no-plot"),
                                  ("models", "info", "--json")])
def test_a_reader_that_left_ends_the_command_quietly(record, args):
    """report --json | head printed "facevalue: Broken pipe"; now as a tool
    killed by SIGPIPE: nothing said, status 128 + 13."""
    import signal

    args = [str(record) if a == "RECORD" else a for a in args]
    process = subprocess.Popen([sys.executable, "-m", "facevalue.tui.cli", *args], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    process.stdout.close()  # gone before the command writes a byte
    err = process.stderr.read()
    assert process.wait(timeout=60) == 128 + signal.SIGPIPE and err == "", err


@pytest.mark.parametrize("content, locked, said", [
    (b"\x89PNG", True, "Permission denied"),  # OpenCV printed "[ WARN:0@0.395] … findDecoder imread_('lock.png')"
    (b"", False, "the file is empty"),
    (b"not a png", False, "OpenCV could not decode it"),
])
def test_landmarks_on_an_image_it_cannot_read_is_one_line_before_the_model_loads(unreadable, content, locked, said):
    folder, run = unreadable
    (folder / "lock.png").write_bytes(content)
    if locked:
        lock(folder / "lock.png")
    assert one_line(run("landmarks", "lock.png")) == f"facevalue: cannot read image 'lock.png': {said}"


def test_bench_tui_refuses_a_size_the_app_only_asks_to_resize(capsys):
    """Below 80×24 the app shows the resize notice alone, and its session waits: the bench would never end."""
    from facevalue.tui.cli import main

    assert main(["bench", "tui", "--size", "60x20"]) == 2
    assert capsys.readouterr().err == ("facevalue: --size 60x20: expected at least 80x24, the smallest terminal the app "
                                       "runs in\n")


def test_models_install_of_a_folder_says_it_is_one(tmp_path):
    """models install --model . --force said "'.' does not exist"."""
    assert one_line(run_cli("models", "install", "--model", ".", "--force", cwd=tmp_path)) == (
        "facevalue: model file '.' is a folder: expected a face_landmarker.task bundle file")


def test_report_of_a_study_folder_points_to_study_report(tmp_path):
    """It stopped on the study's log.jsonl, "not a session record", and said no more."""
    assert run_cli("study", "new", "s", cwd=tmp_path).returncode == 0
    assert one_line(run_cli("report", "s", cwd=tmp_path)) == (
        "facevalue: s: is a study folder (its log.jsonl is not a session record); expected 'facevalue study report s', "
        "or one of its records in s/participants/")


def test_the_top_level_help_says_which_bench_prints_a_table(capsys):
    """facevalue --help said bench prints JSON; bench sensor prints a table."""
    from facevalue.tui.cli import main

    with pytest.raises(SystemExit):
        main(["--help"])
    assert "measure speed (JSON on stdout; sensor: a table, or --json)" in capsys.readouterr().out
