"""``facevalue run`` in a real pseudo-terminal, as a person starts it: the
first screen, a few steps, quit; and a dropped connection (SIGHUP) leaves a
readable record."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

from facevalue.engine.run.record import read_session

ANSI = re.compile(r"\x1b\[[0-9;?<>=]*[ -/]*[@-~]|\x1b[()][0-9A-Za-z]|\x1b[=>]|\x1b\][^\x07]*\x07")


class Terminal:
    def __init__(self, args: list[str], cwd: Path, size=(80, 24), controlling: bool = False) -> None:
        """``controlling``: the pty is the app's controlling terminal, as an SSH
        session's is its login shell's (closed, the kernel sends it SIGHUP)."""
        self.master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", size[1], size[0], 0, 0))
        env = {**os.environ, "TERM": "xterm-256color", "COLUMNS": str(size[0]), "LINES": str(size[1])}
        def started() -> None:
            # as from a login shell: a test run under nohup would hand down an ignored SIGHUP
            signal.signal(signal.SIGHUP, signal.SIG_DFL)
            if controlling:  # in its own session already (start_new_session), on the pty
                fcntl.ioctl(0, termios.TIOCSCTTY, 0)

        self.process = subprocess.Popen([sys.executable, "-m", "facevalue.tui.cli", *args], stdin=slave, stdout=slave,
                                        stderr=slave, cwd=cwd, env=env, start_new_session=True, preexec_fn=started)
        os.close(slave)
        self.seen = ""

    def read_until(self, text: str, limit: float = 60.0) -> str:
        """Reads until ``text`` appears on screen (escape codes removed). The
        limit only bounds how long a broken app keeps the test waiting."""
        deadline = time.monotonic() + limit
        raw = ""
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.master], [], [], 0.1)
            if ready:
                try:
                    raw += os.read(self.master, 65536).decode("utf-8", "replace")
                except OSError:
                    break
                self.seen = ANSI.sub("", raw)
                if text in self.seen:
                    return self.seen
            elif self.process.poll() is not None:
                break
        raise AssertionError(f"{text!r} never appeared; the screen showed: {self.seen[-800:]!r}")

    def read_to_end(self, limit: float = 30.0) -> str:
        """What the app writes from now until it ends, escape codes kept (to
        see the terminal restored). The limit only bounds a broken app."""
        raw = b""
        deadline = time.monotonic() + limit
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.master], [], [], 0.1)
            try:
                chunk = os.read(self.master, 65536) if ready else b""
            except OSError:  # the pty's other end closed: it has ended
                break
            raw += chunk
            if not ready and self.process.poll() is not None:
                break
        return raw.decode("utf-8", "replace")

    def send(self, keys: str) -> None:
        os.write(self.master, keys.encode())

    def wait(self, limit: float = 30.0) -> int:
        try:
            return self.process.wait(timeout=limit)
        finally:
            os.close(self.master)


@pytest.fixture
def terminal(tmp_path):
    made = []

    def start(*args: str, controlling: bool = False) -> Terminal:
        t = Terminal(list(args), tmp_path, controlling=controlling)
        made.append(t)
        return t

    yield start
    for t in made:
        if t.process.poll() is None:
            t.process.kill()
            t.process.wait()


def test_a_new_user_starts_watches_and_quits(terminal, tmp_path):
    t = terminal("run", "--step-seconds", "0.05", "--camera", "99")  # no /dev/video99: no camera
    t.read_until("an agent learns what you want from your face")
    t.read_until("no camera at /dev/video99")  # the screen says who the user will be
    t.send("\r")
    t.read_until("Episode 1/15")
    t.send(" ")  # feedback on top of the simulated user
    t.read_until("feedback")
    t.send("q")
    t.read_until("Quit?")
    t.send("y")
    assert t.wait() == 0
    [record] = (tmp_path / "sessions").glob("*.jsonl")
    assert len(read_session(record).steps) > 0


def _running(terminal, tmp_path, step_seconds: str, steps: int, controlling: bool = False) -> tuple[Terminal, Path]:
    """A simulated user's session started from the first screen, ``steps`` steps in, and its record."""
    t = terminal("run", "--user", "simulated", "--step-seconds", step_seconds, controlling=controlling)
    t.read_until("an agent learns what you want")
    t.send("\r")
    t.read_until("Episode 1/15")
    [record] = (tmp_path / "sessions").glob("*.jsonl")
    while len(read_session(record).steps) < steps:
        t.read_until("step")
    return t, record


def test_a_dropped_connection_leaves_a_readable_record(terminal, tmp_path):
    t, record = _running(terminal, tmp_path, "0.02", 5)
    os.killpg(t.process.pid, signal.SIGHUP)  # what closing an SSH session sends
    assert t.wait() == 128 + signal.SIGHUP
    session = read_session(record)
    assert session.header["agent"] == "face-sarsa" and len(session.steps) >= 5
    assert session.end is not None  # closed in order, as quitting closes it (it had no end line)


@pytest.mark.parametrize("number", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_or_sigint_restores_the_terminal_and_closes_the_record(terminal, tmp_path, number):
    """After kill -TERM the terminal stayed on the app's alternate screen with typed text invisible."""
    t, record = _running(terminal, tmp_path, "0.05", 3)
    t.process.send_signal(number)
    raw = t.read_to_end()
    assert t.wait() == 128 + number
    assert "\x1b[?1049l" in raw  # back from the alternate screen
    assert f"facevalue: stopped ({signal.Signals(number).name})" in raw
    session = read_session(record)
    assert session.end is not None and len(session.steps) >= 3  # closed in order: its end line written


def test_a_terminal_that_hangs_up_without_a_signal_ends_the_run(terminal, tmp_path):
    # under make, or an SSH link that drops, the app is not the terminal's
    # controlling process: no SIGHUP comes, and Textual's input thread would
    # spin on the dead terminal for ever
    t, record = _running(terminal, tmp_path, "0.05", 8)
    os.close(t.master)  # the terminal goes, and nothing is signalled
    t.master = os.open(os.devnull, os.O_RDONLY)  # for the fixture's close
    # it ends as a hang-up would (printing where the record is fails: there is no terminal)
    assert t.process.wait(timeout=20) == 128 + signal.SIGHUP
    session = read_session(record)
    assert session.end is not None and len(session.steps) >= 8



def test_a_terminal_that_hangs_up_between_fast_steps_ends_the_run(terminal, tmp_path):
    """Textual's writer thread died on the dead terminal's first failed write; a few frames later its queue
    (30 writes) was full, and the app's next write held its event loop for ever: before its check of the
    terminal, or in its shutdown. (At 0.05 s a step it mostly got through; an SSH link's SIGHUP, rarely not.)"""
    t, record = _running(terminal, tmp_path, "0.01", 8)
    os.close(t.master)
    t.master = os.open(os.devnull, os.O_RDONLY)  # for the fixture's close
    assert t.process.wait(timeout=10) == 128 + signal.SIGHUP
    session = read_session(record)
    assert session.end is not None and len(session.steps) >= 8 and not session.problems

def test_a_dropped_ssh_link_ends_the_run_with_its_sighup_status(terminal, tmp_path):
    """The terminal goes from under the app, and the kernel sends SIGHUP (the pty is its controlling terminal,
    as an SSH session's is): the app closed the record at once, but printing where it is then failed on the dead
    terminal, and the command ended with status 1 and a traceback nobody saw."""
    t, record = _running(terminal, tmp_path, "0.05", 3, controlling=True)
    os.close(t.master)
    t.master = os.open(os.devnull, os.O_RDONLY)  # for the fixture's close
    assert t.process.wait(timeout=10) == 128 + signal.SIGHUP
    session = read_session(record)  # closed in order, every step kept
    assert session.end is not None and len(session.steps) >= 3 and not session.problems


def test_bad_options_are_one_line_errors(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "facevalue.tui.cli", "run", *args], capture_output=True, text=True,
                              cwd=tmp_path)

    for args, words in [
        (("--agent", "smart"), ["'smart'", "face-sarsa"]),
        (("--user", "robot"), ["'robot'", "webcam"]),
        (("--grips", "0"), ["--grips 0"]),
        (("--episodes", "0"), ["--episodes 0"]),
        (("--step-seconds", "0"), ["--step-seconds 0"]),
        (("--camera", "nope.mp4"), ["nope.mp4"]),
        (("--load-agent", "missing.npz"), ["missing.npz"]),
        (("--agent", "face-sarsa", "--load-critic", "x.npz"), ["x.npz"]),
    ]:
        result = run(*args)
        assert result.returncode == 2, (args, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and all(w in lines[0] for w in words), (args, result.stderr)
    # not a terminal: said, not a traceback
    result = run("--user", "simulated")
    assert result.returncode == 2 and "needs a terminal" in result.stderr


def test_a_file_saved_for_another_agent_is_refused_in_one_line(tmp_path):
    import numpy as np

    from facevalue.engine.learning.agents import make_agent
    from facevalue.engine.learning.agents.io import save_agent
    from facevalue.engine.world.task import TaskConfig

    agent = make_agent("task-sarsa", TaskConfig(), np.random.default_rng(0))
    path = save_agent(tmp_path / "task.npz", agent.learner)
    result = subprocess.run([sys.executable, "-m", "facevalue.tui.cli", "run", "--agent", "face-sarsa", "--load-agent", str(path)],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "features" in result.stderr


def test_quitting_after_an_earlier_save_says_what_was_not_saved(terminal, tmp_path):
    t = terminal("run", "--user", "simulated", "--step-seconds", "0.02")
    t.read_until("an agent learns what you want")
    t.send("\r")
    t.read_until("Episode 1/15")
    t.send("s")
    t.read_until("agent saved to")
    [record] = (tmp_path / "sessions").glob("*.jsonl")
    steps = len(read_session(record).steps)
    while len(read_session(record).steps) < steps + 5:
        t.read_until("step")
    t.send("q")
    t.read_until("Quit?")
    t.send("y")  # without saving again
    t.read_until("were not saved")
    assert t.wait() == 0
    said = re.search(r"agent saved in \S+-agent\.npz at step (\d+) \(the (\d+) steps after it were not saved\)",
                     t.seen.replace("\r\n", " "))
    assert said and int(said[2]) >= 5, t.seen[-400:]


def _saved_like_the_app(path, name: str, grips: int):
    """A file as 's' saves it: the agent's kind and the session's options beside the weights."""
    import numpy as np

    from facevalue.engine.learning.agents import make_agent
    from facevalue.engine.learning.agents.io import save_agent, save_critic
    from facevalue.engine.learning.variants import variant
    from facevalue.engine.world.task import TaskConfig

    agent = make_agent(name, TaskConfig(grips=grips), np.random.default_rng(0), variant("tuned", name))
    extra = {"agent": name, "grips": grips, "objects": 4, "variant": "tuned"}
    save_critic(path.with_name(path.stem + "-critic.npz"), agent.learner, extra, agent.face)
    return save_agent(path, agent.learner, extra, agent.face)


def test_without_agent_the_kind_that_saved_the_file_is_the_kind_loaded(tmp_path):
    path = _saved_like_the_app(tmp_path / "ac.npz", "face-ac", grips=4)
    for flag, given in (("--load-agent", path), ("--load-critic", path.with_name("ac-critic.npz"))):
        result = subprocess.run([sys.executable, "-m", "facevalue.tui.cli", "run", "--user", "simulated", flag, str(given)],
                                capture_output=True, text=True, cwd=tmp_path)
        # loaded: what stops it is only that the test's stdin is no terminal
        assert result.returncode == 2 and "needs a terminal" in result.stderr, (flag, result.stderr)


def test_the_advice_for_a_file_of_another_session_names_every_option_to_start_with(tmp_path):
    path = _saved_like_the_app(tmp_path / "ac8.npz", "face-ac", grips=8)
    result = subprocess.run([sys.executable, "-m", "facevalue.tui.cli", "run", "--agent", "face-ac", "--load-agent", str(path)],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 2
    assert "start with those" in result.stderr and "--agent face-ac --grips 8 --objects 4" in result.stderr
    folder = tmp_path / "saved"
    folder.mkdir()
    result = subprocess.run([sys.executable, "-m", "facevalue.tui.cli", "run", "--load-agent", str(folder)],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 2 and f"--load-agent {folder}: is a folder; expected a .npz" in result.stderr
