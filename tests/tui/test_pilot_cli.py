"""``facevalue pilot`` and ``facevalue report`` as a user runs them: real
subprocesses, a real process pool, real files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from facevalue.engine.experiments.catalog import EXPERIMENTS


def run_cli(*args, cwd=None):
    env = {**os.environ, "COLUMNS": "120"}  # the table's width when stdout is not a terminal
    return subprocess.run([sys.executable, "-m", "facevalue.tui.cli", *args], capture_output=True, text=True, cwd=cwd, env=env)


TINY = ("--users", "2", "--episodes", "2", "--grips", "2", "--seed", "1")


@pytest.fixture(scope="module")
def pilot_run(tmp_path_factory):
    """One pooled run with --json, --out and --record."""
    where = tmp_path_factory.mktemp("pilot")
    result = run_cli("pilot", "infinite", *TINY, "--workers", "2", "--json", "--out", "out", "--record",
                     "--sessions-dir", "records", cwd=where)
    return where, result


def test_pilot_json_is_all_of_stdout(pilot_run):
    where, result = pilot_run
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)  # nothing but the JSON
    (setting,) = data["settings"]
    assert data["experiment"] == "infinite" and data["users"] == 2 and data["workers"] == 2
    assert setting["objects"] is None and setting["perfect_total_steps"] == 22
    assert set(setting["agents"]) == {"face-sarsa", "task-sarsa", "oracle"}
    assert "sessions" in result.stderr  # the progress bar
    written = json.loads((where / "out" / "results.json").read_text())
    assert written["settings"] == data["settings"]
    assert sorted(p.name for p in (where / "out").iterdir()) == [
        "infinite-infinite-grips-2.csv", "infinite-infinite-grips-2.png", "infinite.png", "results.json"]
    assert len(list((where / "records").glob("*.jsonl"))) == 6


def test_pilot_serial_table_matches_the_pooled_run(pilot_run, tmp_path):
    _, pooled = pilot_run
    serial = run_cli("pilot", "infinite", *TINY, "--workers", "1", "--json", cwd=tmp_path)
    assert json.loads(serial.stdout)["settings"] == json.loads(pooled.stdout)["settings"]
    table = run_cli("pilot", "infinite", *TINY, "--workers", "1", cwd=tmp_path)
    assert table.returncode == 0, table.stderr
    for text in ("face-sarsa", "task-sarsa", "oracle", "2 grips", "p steps", "cumulative steps", "sessions in",
                 "not recorded: --record"):
        assert text in table.stdout, text
    assert not (tmp_path / "sessions").exists()  # records only when asked


def test_report_on_a_folder_and_a_file(pilot_run):
    where, _ = pilot_run
    folder = run_cli("report", "records", cwd=where)
    assert folder.returncode == 0, folder.stderr
    assert "6 sessions" in folder.stdout and "oracle" in folder.stdout and "cumulative steps" in folder.stdout
    one = sorted((where / "records").glob("*oracle*"))[0]
    single = run_cli("report", str(one), "--json", cwd=where)
    (summary,) = json.loads(single.stdout)["sessions"]
    data = json.loads((where / "out" / "results.json").read_text())["settings"][0]["agents"]["oracle"]
    assert summary["steps"] == data["steps_per_episode"][0] and summary["presses"] == data["presses"][0]


def test_report_reads_a_file_named_twice_once(pilot_run):
    where, _ = pilot_run
    one = sorted((where / "records").glob("*oracle*"))[0]
    result = run_cli("report", "records", str(one), str(one), "--json", cwd=where)
    assert len(json.loads(result.stdout)["sessions"]) == 6


def test_report_on_a_pilots_out_folder_shows_the_pilot_again(pilot_run, tmp_path):
    where, pooled = pilot_run
    table = run_cli("report", "out", "--no-plot", cwd=where)
    assert table.returncode == 0, table.stderr
    for text in ("face-sarsa", "task-sarsa", "oracle", "2 grips", "p steps"):
        assert text in table.stdout, text
    again = run_cli("report", "out", "--json", cwd=where)
    assert json.loads(again.stdout)["settings"] == json.loads(pooled.stdout)["settings"]
    both = json.loads(run_cli("report", "out", "records", "--json", cwd=where).stdout)
    assert len(both["sessions"]) == 6 and both["pilots"][0]["experiment"] == "infinite"
    (tmp_path / "results.json").write_text('{"format": "something else"}')
    refused = run_cli("report", str(tmp_path))
    assert refused.returncode == 2
    assert f"{tmp_path / 'results.json'}: format 'something else', expected a pilot's results" in refused.stderr


def test_report_warns_about_a_torn_line_and_goes_on(pilot_run, tmp_path):
    where, _ = pilot_run
    source = sorted((where / "records").glob("*task-sarsa*"))[0]
    torn = tmp_path / "torn.jsonl"
    torn.write_bytes(source.read_bytes() + b'{"type":"step","ep')
    result = run_cli("report", str(torn), "--no-plot")
    assert result.returncode == 0, result.stderr
    lines = source.read_text().count("\n")
    assert f"warning: {torn}:{lines + 1}: skipped a torn last line" in result.stderr
    assert "task-sarsa" in result.stdout


@pytest.mark.parametrize("args, message", [
    (("report", "missing"), "missing: no such session file or folder"),
    (("pilot", "infinite", "--objects", "3"), "grid only"),
    (("pilot", "grid", "--variant", "best"), "unknown variant 'best': expected one of"),
    (("pilot", "grid", "--population", "x"), "unknown population 'x'"),
    (("pilot", "grid", "--users", "0"), "facevalue: --users 0: expected a whole number from 1 to 10000"),
    (("pilot", "transfer", "--objects", "2"), "grid only"),
    (("run", "--camera", "."), "--camera .: image folder '.' has no images"),
    (("pilot", "infinite", "--set", "sarsa.lam=5"), "--set sarsa.lam=5: lam must be in [0, 1], got 5.0"),
    (("pilot", "infinite", "--set", "wait_steps=-1"), "--set wait_steps=-1: wait_steps must be 0 or more"),
    (("pilot", "infinite", "--workers", "0"), "--workers 0: expected a whole number from 1 to 512"),
    (("pilot", "infinite", "--set", "face.tiles=0"), "--set face.tiles=0: tiles must be at least 1, got 0"),
    (("pilot", "infinite", "--set", "face.tilings=0"), "--set face.tilings=0: tilings must be at least 1, got 0"),
    (("pilot", "infinite", "--set", "face.pca_every=0"), "--set face.pca_every=0: pca_every must be at least 1"),
    (("pilot", "infinite", "--set", "face.smoothing=-1"), "--set face.smoothing=-1: smoothing must be in (0, 1]"),
    (("bench", "learner", "--grips", "0"), "--grips 0: expected a whole number from 1 to 9"),
    (("bench", "sensor", "--users", "1"), "--users 1: expected a whole number from 2 to 10000"),
    (("bench", "sensor", "--amplitude", "0"), "--amplitude 0.0: expected more than 0 and at most 0.5"),
    (("pilot", "infinite", "--sensor", "webcam"), "unknown sensor 'webcam': expected one of landmarks, tracker, tracker-model"),
    (("run", "--user", "simulated", "--sensor", "tracker-model"), "unknown sensor 'tracker-model': expected one of landmarks, tracker"),
    (("pilot", "transfer", "--sensor", "tracker"), "--sensor tracker: transfer runs with the landmarks only"),
])
def test_errors_are_one_line(args, message, tmp_path):
    result = run_cli(*args, cwd=tmp_path)
    assert result.returncode == 2
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("facevalue: ") and message in last


def test_a_file_that_is_not_a_video_or_a_folder_is_refused_before_anything_runs(tmp_path):
    (tmp_path / "notes.txt").write_text("not a video\n")
    result = run_cli("run", "--camera", "notes.txt", cwd=tmp_path)
    assert result.returncode == 2 and "--camera notes.txt: cannot read video 'notes.txt'" in result.stderr
    result = run_cli("pilot", "infinite", "--users", "1", "--out", "notes.txt", cwd=tmp_path)
    assert result.returncode == 2 and "--out notes.txt: is a file; expected a folder" in result.stderr
    assert "sessions" not in result.stderr  # refused before the run, not after it


def test_report_on_garbage(tmp_path):
    (tmp_path / "junk.jsonl").write_text("PK\x03\x04 not a record\n")
    result = run_cli("report", "junk.jsonl", cwd=tmp_path)
    assert result.returncode == 2 and "junk.jsonl:1: not a session record" in result.stderr
    assert result.stderr.count("\n") == 1


@pytest.mark.parametrize("grips", ["2,four", "4,,8", "4,8,", "4,100"])  # 1 to 9, as run has
def test_bad_lists_name_the_option(grips, tmp_path):
    result = run_cli("pilot", "grid", "--grips", grips, cwd=tmp_path)
    assert result.returncode == 2 and "--grips" in result.stderr and f"'{grips}'" in result.stderr


def test_the_pilot_reports_the_workers_it_can_use(tmp_path):
    result = run_cli("pilot", "infinite", "--users", "1", "--episodes", "1", "--grips", "2", "--workers", "64",
                     "--no-plot", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "3 sessions in" in result.stdout and " on 3 workers " in result.stdout  # a process per session, no more
    result = run_cli("pilot", "infinite", "--users", "1", "--episodes", "1", "--grips", "2", "--workers", "64",
                     "--json", cwd=tmp_path)
    assert json.loads(result.stdout)["workers"] == 3


@pytest.mark.parametrize("flag", ["--load-agent", "--load-critic"])
def test_an_empty_or_truncated_agent_file_is_one_line(flag, tmp_path):
    from facevalue.engine.learning.agents.io import save_agent
    from facevalue.engine.learning.agents.sarsa import SarsaAgent

    (tmp_path / "empty.npz").write_bytes(b"")
    whole = save_agent(tmp_path / "whole", SarsaAgent(4000, 3)).read_bytes()
    (tmp_path / "cut.npz").write_bytes(whole[:5000])
    expected = "not a facevalue agent file (expected the .npz archive facevalue saves an agent or critic in)"
    for name, problem in (("empty.npz", "is empty"), ("cut.npz", "is a truncated or damaged archive")):
        result = run_cli("run", "--agent", "face-ac", "--user", "simulated", flag, name, "--no-record", cwd=tmp_path)
        assert result.returncode == 2 and result.stderr == f"facevalue: {name}: {problem}, {expected}\n"


def test_the_command_line_knows_every_experiment():
    result = run_cli("pilot", "--help", cwd=".")
    assert result.returncode == 0
    help_text = " ".join(result.stdout.split())
    for name, exp in EXPERIMENTS.items():
        assert f"{name}: {' '.join(exp.summary.split())}" in help_text


@pytest.mark.parametrize("args, message", [
    (("--nosuch",), "facevalue: error: unrecognized arguments: --nosuch (expected a COMMAND first: run, pilot"),
    (("run", "--nosuch"), "facevalue run: error: unrecognized arguments: --nosuch"),
    (("pilot", "grid", "--bad", "1"), "facevalue pilot: error: unrecognized arguments: --bad 1"),
])
def test_an_unknown_option_is_named_by_the_command_it_was_given_to(args, message, tmp_path):
    result = run_cli(*args, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith(message)


def test_report_takes_several_paths(pilot_run):
    where, _ = pilot_run
    oracles = sorted(str(p) for p in (where / "records").glob("*oracle*"))
    result = run_cli("report", *oracles, "--json", cwd=where)
    assert result.returncode == 0, result.stderr
    assert [s["file"] for s in json.loads(result.stdout)["sessions"]] == oracles


def test_a_short_tracker_pilot_runs_on_a_pool(tmp_path):
    """Two users, two episodes, each worker with its own Landmarker (closed
    at its exit: tests/engine/sensor/test_render.py), nothing on stderr but
    the progress bar."""
    result = run_cli("pilot", "infinite", *TINY, "--workers", "2", "--json", "--sensor", "tracker", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["sensor"] == "tracker" and data["workers"] == 2
    face = data["settings"][0]["agents"]["face-sarsa"]
    assert face["frames_tracked"] == face["total_steps"]
    assert "Exception" not in result.stderr and "Traceback" not in result.stderr, result.stderr


def test_run_refuses_the_tracker_sensor_for_a_person(tmp_path):
    result = run_cli("run", "--user", "webcam", "--sensor", "tracker", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip() == ("facevalue: --sensor tracker is how a simulated user's face is seen: it needs "
                                     "--user simulated (your own face is always read by the tracker)")


def test_a_stopped_pilot_takes_its_workers_with_it(tmp_path):
    """SIGTERM (kill, a batch scheduler) ends the run with status 143 and no
    process of it left: before, the pool's fork server and workers outlived it."""
    process = subprocess.Popen([sys.executable, "-m", "facevalue.tui.cli", "pilot", "infinite", "--users", "4", "--grips", "8",
                                "--population", "slow", "--workers", "2", "--no-plot"],
                               cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)  # its own process group, which the pool's processes join
    try:
        deadline = time.monotonic() + 60
        while len(_group(process.pid)) < 3 and time.monotonic() < deadline:  # it, the fork server and a worker
            time.sleep(0.2)
        assert len(_group(process.pid)) >= 3, "the pool never started"
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=30)
        assert process.returncode == 143 and "stopped (SIGTERM)" in err, err
        deadline = time.monotonic() + 10
        while _group(process.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not _group(process.pid), f"left running: {_group(process.pid)}"
    finally:
        if _group(process.pid):
            os.killpg(process.pid, signal.SIGKILL)


def _group(pgid: int) -> list[int]:
    """The live (not zombie) processes in process group ``pgid``."""
    out = subprocess.run(["ps", "-eo", "pid=,pgid=,stat="], capture_output=True, text=True, check=True).stdout
    return [int(pid) for pid, group, stat in (line.split() for line in out.splitlines())
            if int(group) == pgid and not stat.startswith("Z")]


ONE = ("--users", "1", "--episodes", "1", "--grips", "2", "--no-oracle", "--workers", "1", "--no-plot")


def test_a_new_pilot_into_a_folder_with_results_refuses_without_force(tmp_path):
    """A second pilot deleted the first's CSV and PNGs and said only "wrote 4 files"."""
    assert run_cli("pilot", "infinite", *ONE, "--out", "out", cwd=tmp_path).returncode == 0
    before = {p.name: p.read_bytes() for p in (tmp_path / "out").iterdir()}
    refused = run_cli("pilot", "grid", *ONE, "--objects", "2", "--out", "out", cwd=tmp_path)
    assert refused.returncode == 2 and refused.stdout == ""
    assert refused.stderr == ("facevalue: --out out: holds an earlier pilot infinite's results; expected a new folder, "
                              "or --force to replace them\n")
    assert {p.name: p.read_bytes() for p in (tmp_path / "out").iterdir()} == before  # untouched, no lock left
    forced = run_cli("pilot", "grid", *ONE, "--objects", "2", "--out", "out", "--force", cwd=tmp_path)
    assert forced.returncode == 0 and "(replacing the earlier pilot infinite's results: --force)" in forced.stdout
    assert json.loads((tmp_path / "out" / "results.json").read_text())["experiment"] == "grid"


def test_a_folder_another_pilot_is_writing_in_is_refused_naming_it(tmp_path):
    """Two pilots on one --out at once both exited 0, and only one's files remained."""
    first = subprocess.Popen([sys.executable, "-m", "facevalue.tui.cli", "pilot", "infinite", "--users", "4", "--grips", "8",
                              "--population", "slow", "--workers", "1", "--no-plot", "--out", "out"],
                             cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             start_new_session=True)
    try:
        lock = tmp_path / "out" / ".facevalue-lock"
        deadline = time.monotonic() + 30
        while not (lock.exists() and lock.read_text()) and time.monotonic() < deadline:
            time.sleep(0.1)
        second = run_cli("pilot", "grid", *ONE, "--out", "out", cwd=tmp_path)
        assert second.returncode == 2 and second.stderr.startswith(
            f"facevalue: --out out: in use by pid {first.pid} (facevalue pilot infinite, since "), second.stderr
        assert second.stderr.endswith("); wait for it to end, or choose another folder\n")
        assert second.stderr.count("\n") == 1
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=30)
    finally:
        if _group(first.pid):
            os.killpg(first.pid, signal.SIGKILL)
    # killed, it holds nothing: the kernel let its lock go
    again = run_cli("pilot", "infinite", *ONE, "--out", "out", cwd=tmp_path)
    assert again.returncode == 0, again.stderr


def test_an_out_lock_left_by_a_pilot_killed_with_sigkill_is_taken_over(tmp_path):
    """kill -9 runs no finally: the lock file stays, naming a process that is
    gone. The kernel let its flock go with it, so the next pilot takes it."""
    first = subprocess.Popen([sys.executable, "-m", "facevalue.tui.cli", "pilot", "infinite", "--users", "4", "--grips", "8",
                              "--population", "slow", "--workers", "1", "--no-plot", "--out", "out"],
                             cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    lock = tmp_path / "out" / ".facevalue-lock"
    try:
        deadline = time.monotonic() + 30
        while not (lock.exists() and lock.read_text()) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert first.poll() is None, "the pilot ended before it could be killed"
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
    assert lock.read_text().startswith(f"pid {first.pid} (facevalue pilot infinite, since ")  # left behind
    assert not (tmp_path / "out" / "results.json").exists()
    again = run_cli("pilot", "infinite", *ONE, "--out", "out", cwd=tmp_path)
    assert again.returncode == 0 and "in use" not in again.stderr, again.stderr
    assert (tmp_path / "out" / "results.json").is_file() and not lock.exists()  # taken over, and let go
