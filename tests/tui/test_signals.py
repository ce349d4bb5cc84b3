"""SIGINT (Ctrl-C, sent to the terminal's whole process group), SIGTERM
(kill, a batch scheduler) and SIGHUP (a closed terminal, to the group too)
in pilot, sweep and study run: real subprocesses, each ended by a real
signal. Each says one line, ends with status 128 + the signal and leaves no
process of its own behind. The three signals of a command run at once."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

SAID = {signal.SIGINT: "facevalue: interrupted", signal.SIGTERM: "facevalue: stopped (SIGTERM)",
        signal.SIGHUP: "facevalue: stopped (SIGHUP)"}
#: How each comes: Ctrl-C and a hang-up reach the terminal's process group, kill the process alone.
TO_THE_GROUP = {signal.SIGINT: True, signal.SIGTERM: False, signal.SIGHUP: True}


def _group(pgid: int) -> list[int]:
    """The live (not zombie) processes in process group ``pgid``."""
    out = subprocess.run(["ps", "-eo", "pid=,pgid=,stat="], capture_output=True, text=True, check=True).stdout
    return [int(pid) for pid, group, stat in (line.split() for line in out.splitlines())
            if int(group) == pgid and not stat.startswith("Z")]


def _default_signals() -> None:
    # as from a login shell: a test run in the background (or under nohup) hands down ignored SIGINT and SIGHUP
    for number in (signal.SIGINT, signal.SIGHUP):
        signal.signal(number, signal.SIG_DFL)


def stop_each(args: list[str], cwd: Path, ready: Callable[[subprocess.Popen, Path], bool], within: float = 60,
              tmpdir: bool = False) -> None:
    """Starts ``facevalue ARGS`` once for each signal (in its own folder under
    ``cwd``, its own process group; with ``tmpdir``, its TMPDIR), sends each
    its signal once ``ready``, and checks what each said and left, each ended
    ``within`` seconds of the last wait."""
    runs = {}
    for number in SAID:
        folder = cwd / signal.Signals(number).name
        folder.mkdir(exist_ok=True)
        env = {**os.environ, "TMPDIR": str(folder)} if tmpdir else None
        runs[number] = (folder, subprocess.Popen(
            [sys.executable, "-m", "facevalue.tui.cli", *args], cwd=folder, stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=_default_signals, env=env))
    try:
        waiting = dict(runs)
        deadline = time.monotonic() + 120  # only how long a broken command keeps the test waiting
        while waiting and time.monotonic() < deadline:
            for number, (folder, process) in list(waiting.items()):
                assert process.poll() is None, f"{args} ended before its {signal.Signals(number).name}"
                if ready(process, folder):
                    if TO_THE_GROUP[number]:
                        os.killpg(process.pid, number)
                    else:
                        process.send_signal(number)
                    del waiting[number]
            time.sleep(0.1)
        assert not waiting, f"never ready: {args}"
        for number, (folder, process) in runs.items():
            _, err = process.communicate(timeout=within)
            name = signal.Signals(number).name
            assert process.returncode == 128 + number, (name, err)
            lines = [line for line in err.splitlines() if line.startswith("facevalue:") or "Trial" in line
                     or "Traceback" in line or "Error" in line]
            assert lines == [SAID[number]], (name, err)
            deadline = time.monotonic() + 10
            while _group(process.pid) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert not _group(process.pid), f"{name} left running: {_group(process.pid)}"
    finally:
        for _, process in runs.values():
            if _group(process.pid):
                os.killpg(process.pid, signal.SIGKILL)


def _pool_started(process: subprocess.Popen, folder: Path) -> bool:
    return len(_group(process.pid)) >= 3  # it, the fork server and a worker


def test_pilot_ends_in_one_line_on_each_signal(tmp_path):
    """Ctrl-C was clean; SIGHUP left no line. (SIGTERM: tests/tui/test_pilot_cli.py too.)"""
    stop_each(["pilot", "infinite", "--users", "4", "--grips", "8", "--population", "slow", "--workers", "2",
               "--no-plot"], tmp_path, _pool_started)



def _measuring(process: subprocess.Popen, folder: Path) -> bool:
    # the bench's session record, in a temporary folder under its TMPDIR: past the bench's 5 warm-up steps
    return any(record.read_bytes().count(b'"type":"step"') > 8 for record in folder.glob("tmp*/*.jsonl"))


def test_bench_tui_ends_in_one_line_on_each_signal(tmp_path):
    """The app took the signal on its event loop and exited, but the bench's pilot kept waiting for steps that
    no longer came, and Textual's run waits for its pilot: SIGTERM, SIGHUP and Ctrl-C left it running until
    killed."""
    stop_each(["bench", "tui", "--steps", "100000", "--step-seconds", "0.1", "--size", "80x24"], tmp_path,
              _measuring, within=10, tmpdir=True)
    for number in SAID:  # its temporary sessions folder removed
        assert not list((tmp_path / signal.Signals(number).name).glob("tmp*")), signal.Signals(number).name


SPEC = """\
experiment = "infinite"
population = "slow"
users = 4
seeds = [7]
grips = [8]
episodes = 15
trials = 3

[params]
face_alpha = { low = 0.01, high = 0.2, log = true }
"""


def test_sweep_ends_in_one_line_on_each_signal(tmp_path):
    """Ctrl-C printed Optuna's "Trial 0 failed with parameters: … KeyboardInterrupt()", a traceback and
    "Trial 0 failed with value None." before "facevalue: interrupted"."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    stop_each(["sweep", str(spec), "--workers", "2", "--out", "out"], tmp_path, _pool_started)
    import optuna

    from facevalue.engine.experiments.sweep import load_study

    for number in SAID:  # the trial each stopped is failed in the storage, as Optuna fails Ctrl-C's
        study, _ = load_study(tmp_path / signal.Signals(number).name / "out")
        states = [t.state for t in study.trials]
        assert states == [optuna.trial.TrialState.FAIL], (signal.Signals(number).name, states)


STUDY = """\
[study]
episodes = 1000

[[conditions]]
agent = "face-sarsa"

[[conditions]]
agent = "task-sarsa"
"""


def test_a_headless_study_session_ends_in_one_line_on_each_signal(tmp_path):
    """SIGTERM and SIGHUP killed it with nothing said and its record without an end line; the log had no
    end of the attempt (status: killed, but not by what, nor its seconds)."""
    from facevalue.engine.study.folder import Study

    for number in SAID:  # made here, not by three more processes: it is the session that is signalled
        folder = tmp_path / signal.Signals(number).name
        folder.mkdir()
        Study.create(folder / "study", STUDY)

    def recording(process: subprocess.Popen, folder: Path) -> bool:
        records = list(folder.glob("study/participants/P01/*.jsonl"))
        return bool(records) and records[0].stat().st_size > 20_000  # a few steps in

    stop_each(["study", "run", "study", "--participant", "P01", "--user", "simulated", "--headless"], tmp_path,
              recording)
    import json

    from facevalue.engine.run.record import read_session

    for number in SAID:  # closed in order: its end line written, and the attempt logged as killed by it
        name = signal.Signals(number).name
        [record] = (tmp_path / name).glob("study/participants/P01/*.jsonl")
        assert read_session(record).end is not None, name
        last = json.loads((tmp_path / name / "study" / "log.jsonl").read_text().splitlines()[-1])
        assert (last["event"], last["how"], last["signal"], last["record"]) == ("ended", "killed", name, record.name)


def test_a_study_session_in_the_app_ends_in_order_on_each_signal(tmp_path, capsys):
    """study run in a real terminal, one participant for each signal, and one
    more stopped by SIGTERM at the consent screen. The app restored the
    terminal and closed the record, but the command then said nothing, ended
    with status 0 and logged the attempt as quit, and one stopped before the
    participant agreed as declined."""
    import json

    from facevalue.engine.run.record import read_session
    from facevalue.engine.study.folder import Study
    from tests.tui.test_study import CONFIG, has_step, tui_session, until
    from tests.tui.test_terminal import Terminal
    from facevalue.tui.cli import main

    folder = Study.create(tmp_path / "study", CONFIG).folder
    sessions = {number: tui_session(folder, f"P0{i}") for i, number in enumerate(SAID, start=1)}
    at_consent = Terminal(["study", "run", str(folder), "--participant", "P09", "--user", "simulated"], tmp_path,
                          size=(100, 30))
    try:
        at_consent.read_until("I agree")
        recorded = {}
        for number, (t, participant) in sessions.items():
            until(lambda: any(has_step(r) for r in participant.glob("*.jsonl")))
            [record] = participant.glob("*.jsonl")
            recorded[number] = len(read_session(record).steps)
            if TO_THE_GROUP[number]:
                os.killpg(t.process.pid, number)
            else:
                t.process.send_signal(number)
        at_consent.process.send_signal(signal.SIGTERM)
        said = at_consent.read_to_end()
        assert at_consent.wait() == 128 + signal.SIGTERM
        assert "\x1b[?1049l" in said and "P09's session 1 was stopped before they agreed: nothing was recorded" in said
        assert "facevalue: stopped (SIGTERM)" in said and not (folder / "participants" / "P09").exists()
        for number, (t, participant) in sessions.items():
            name = signal.Signals(number).name
            said = t.read_to_end()
            assert t.wait() == 128 + number, (name, said[-400:])
            assert "\x1b[?1049l" in said, name  # back from the alternate screen
            assert said.rstrip().endswith(f"facevalue: stopped ({name})"), (name, said[-400:])
            [record] = participant.glob("*.jsonl")
            session = read_session(record)  # closed in order, every step seen before the signal kept
            assert session.end is not None and len(session.steps) >= recorded[number], name
            deadline = time.monotonic() + 10
            while _group(t.process.pid) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert not _group(t.process.pid), f"{name} left running: {_group(t.process.pid)}"
    finally:
        for t in (at_consent, *(t for t, _ in sessions.values())):
            if _group(t.process.pid):
                os.killpg(t.process.pid, signal.SIGKILL)
    events = [json.loads(line) for line in (folder / "log.jsonl").read_text().splitlines()]
    assert not [e for e in events if e["event"] == "declined"]  # P09 was stopped, not asked
    ended = {e["participant"]: e for e in events if e["event"] == "ended"}
    assert {p: (e["how"], e["signal"]) for p, e in ended.items()} == {
        f"P0{i}": ("killed", signal.Signals(number).name) for i, number in enumerate(SAID, start=1)}
    assert main(["study", "status", str(folder), "--json"]) == 0
    status = {p["participant"]: p for p in json.loads(capsys.readouterr().out)["participants"]}
    for i in range(1, len(SAID) + 1):
        [attempt] = status[f"P0{i}"]["sessions"][0]["attempts"]
        assert not status[f"P0{i}"]["running"] and attempt["ended"] == "killed" and attempt["seconds"] > 0
    assert not list((folder / "locks").iterdir())  # every participant let go
