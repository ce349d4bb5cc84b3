"""Session records survive a kill -9: a real recording process is killed
mid-session and every step it completed is read back."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import warnings

import pytest

from facevalue.engine.run.record import FORMAT, SessionWriter, find_sessions, read_session

#: A recording session in its own process: task-sarsa with a clean simulated
#: user, every step written and then announced on stdout (so the test knows
#: how far it got without timing anything). With "torn", after TORN_AT steps
#: it writes half a line, as a kill during a write would leave it, and stops.
RECORDER = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from facevalue.engine.learning.agents import make_agent
    from facevalue.engine.run.record import SessionWriter
    from facevalue.engine.run.session import Session
    from facevalue.engine.world.task import TaskConfig
    from facevalue.engine.world.populations import make_user

    folder, mode = sys.argv[1], sys.argv[2]
    task = TaskConfig(grips=2, objects=4)
    writer = SessionWriter(folder, {"agent": "task-sarsa", "task": {"grips": 2, "objects": 4}, "episodes": 1000},
                           name="killed.jsonl")
    done = 0

    def on_step(step):
        global done
        writer.write_step(step)
        done += 1
        print(done, flush=True)
        if mode == "torn" and done == 25:
            with open(writer.path, "a") as f:
                f.write('{"type":"step","time":17.5,"episode":')
            print("torn", flush=True)
            time.sleep(600)
        time.sleep(0.001)

    episodes = 0

    def on_episode(episode):
        global episodes
        writer.write_episode(episode)
        episodes += 1
        print(f"episode {episodes}", flush=True)

    agent = make_agent("task-sarsa", task, np.random.default_rng(0))
    Session(task, agent, make_user("clean", 0, 0), episodes=1000, seed=1,
            on_step=on_step, on_episode=on_episode).run()
    """
)


def _start(folder, mode):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-c", RECORDER, str(folder), mode], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def _wait_for(proc, predicate):
    """Reads the child's announcements until ``predicate(line)``; returns the
    last step number announced."""
    last = 0
    for line in proc.stdout:
        line = line.strip()
        if line.isdigit():
            last = int(line)
        if predicate(line):
            return last
    proc.wait()
    raise AssertionError(f"the recorder ended early: {proc.stderr.read()}")


def _kill_9_when(tmp_path, mode, line):
    """Starts the recording child and SIGKILLs it once it prints ``line``."""
    proc = _start(tmp_path, mode)
    try:
        announced = _wait_for(proc, lambda said: said == line)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    return proc, announced


def _complete_lines(path):
    data = path.read_bytes()
    lines = data.split(b"\n")
    return lines[:-1], lines[-1]  # every newline-terminated line, and what follows the last newline


def test_kill_9_mid_session_loses_no_completed_step(tmp_path):
    # well into the session: past its third episode
    proc, announced = _kill_9_when(tmp_path, "plain", "episode 3")
    assert proc.returncode == -signal.SIGKILL
    path = tmp_path / "killed.jsonl"
    complete, tail = _complete_lines(path)
    written_steps = sum(json.loads(line)["type"] == "step" for line in complete)
    written_episodes = sum(json.loads(line)["type"] == "episode" for line in complete)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        record = read_session(path)
    # every step the child finished writing is there, in order; at most the
    # line being written when it died is lost (and reported)
    assert len(record.steps) == written_steps >= announced
    assert len(record.episodes) == written_episodes >= 3
    assert [s["type"] for s in record.steps] == ["step"] * written_steps
    assert record.header["format"] == FORMAT and record.header["agent"] == "task-sarsa"
    by_episode = {}
    for s in record.steps:
        by_episode.setdefault(s["episode"], []).append(s["step"])
    for steps in by_episode.values():
        assert steps == list(range(1, len(steps) + 1))
    for e in record.episodes:
        assert e["steps"] == len(by_episode[e["episode"]])
    assert all(len(s["landmarks"]) == 68 for s in record.steps)
    if tail:
        assert len(caught) == 1 and "torn last line" in str(caught[0].message)
    else:
        assert not caught and not record.problems


def test_a_torn_last_line_is_skipped_with_a_warning(tmp_path):
    proc, announced = _kill_9_when(tmp_path, "torn", "torn")
    path = tmp_path / "killed.jsonl"
    complete, tail = _complete_lines(path)
    assert tail.startswith(b'{"type":"step"') and announced == 25
    with pytest.warns(UserWarning, match=r"killed\.jsonl:\d+: skipped a torn last line"):
        record = read_session(path)
    steps_written = sum(json.loads(line)["type"] == "step" for line in complete)
    assert len(record.steps) == steps_written == 25
    assert len(record.problems) == 1 and f":{len(complete) + 1}:" in record.problems[0]


def test_files_are_owner_only(tmp_path):
    folder = tmp_path / "new" / "sessions"
    with SessionWriter(folder, {"agent": "face-sarsa"}) as writer:
        pass
    assert stat.S_IMODE(os.stat(writer.path).st_mode) == 0o600
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700
    # never appends to another session's file
    with pytest.raises(FileExistsError):
        SessionWriter(folder, {"agent": "x"}, name=writer.path.name)


def _write(path, *lines):
    path.write_text("".join(line + "\n" for line in lines))
    return path


HEADER = json.dumps({"type": "header", "format": FORMAT, "agent": "face-sarsa"})
STEP = json.dumps({"type": "step", "episode": 0, "step": 1})


def test_malformed_lines_are_named_and_the_rest_kept(tmp_path):
    path = _write(tmp_path / "s.jsonl", HEADER, STEP, "{not json", STEP, '["no type"]', STEP)
    with pytest.warns(UserWarning) as caught:
        record = read_session(path)
    assert len(record.steps) == 3
    messages = [str(w.message) for w in caught]
    assert any(f"{path}:3: skipped a malformed line" in m for m in messages)
    assert any(f"{path}:5: skipped a malformed line" in m for m in messages)


def test_not_a_record_names_the_file_and_line(tmp_path):
    with pytest.raises(ValueError, match=r"garbage\.jsonl:1: not a session record.*'hello'"):
        read_session(_write(tmp_path / "garbage.jsonl", "hello", STEP))
    with pytest.raises(ValueError, match=r"other\.jsonl:1: expected a facevalue-session/1 header"):
        read_session(_write(tmp_path / "other.jsonl", json.dumps({"type": "header", "format": "other/9"})))
    with pytest.raises(ValueError, match=r"empty\.jsonl: empty"):
        read_session(_write(tmp_path / "empty.jsonl"))
    with pytest.raises(ValueError, match="no such session file"):
        read_session(tmp_path / "missing.jsonl")


def test_find_sessions(tmp_path):
    with pytest.raises(ValueError, match="no .jsonl session files"):
        find_sessions(tmp_path)
    with pytest.raises(ValueError, match="no such session file or folder"):
        find_sessions(tmp_path / "nope")
    b, a = _write(tmp_path / "b.jsonl", HEADER), _write(tmp_path / "a.jsonl", HEADER)
    assert find_sessions(tmp_path) == [a, b] and find_sessions(a) == [a]


def _with_bad_lines(tmp_path, bad_lines):
    """A record with ``bad_lines(episode)`` between good lines, read: its path,
    the record and the warnings; the good lines all survive."""
    episode = {"type": "episode", "episode": 0, "object": 0, "steps": 2, "presses": 1, "truncated": False}
    path = _write(tmp_path / "s.jsonl", HEADER, STEP, *map(json.dumps, bad_lines(episode)), STEP, json.dumps(episode))
    with pytest.warns(UserWarning) as caught:
        record = read_session(path)
    assert len(record.steps) == 2 and record.episodes == [episode]
    return path, record, [str(w.message) for w in caught]


def test_a_line_with_a_field_of_the_wrong_type_is_skipped_and_named(tmp_path):
    path, record, warned = _with_bad_lines(tmp_path, lambda episode: [
        {"type": "step", "episode": "x", "step": 2},
        {"type": "step", "episode": 0, "step": 2, "reward": None},
        {"type": "step", "episode": 0, "step": True},  # JSON's true is not an integer
        {**episode, "presses": "7"}])
    assert warned == record.problems == [
        f"{path}:3: skipped a line: the step's 'episode' is \"x\", expected an integer",
        f"{path}:4: skipped a line: the step's 'reward' is null, expected a number",
        f"{path}:5: skipped a line: the step's 'step' is true, expected an integer",
        f"{path}:6: skipped a line: the episode's 'presses' is \"7\", expected an integer",
    ]


def test_a_header_with_a_field_of_the_wrong_type_is_refused(tmp_path):
    header = {"type": "header", "format": FORMAT, "agent": "face-sarsa", "episodes": 15,
              "task": {"grips": 4, "objects": None, "track_length": 10, "max_steps": 500}}
    assert read_session(_write(tmp_path / "good.jsonl", json.dumps(header))).header == header
    bad = {**header, "task": {**header["task"], "grips": "four"}}
    with pytest.raises(ValueError, match=r"bad\.jsonl:1: not a valid header: 'task\.grips' is \"four\", "
                       r"expected an integer"):
        read_session(_write(tmp_path / "bad.jsonl", json.dumps(bad), STEP))
    with pytest.raises(ValueError, match=r"'task' is \[4\], expected an object"):
        read_session(_write(tmp_path / "list.jsonl", json.dumps({**header, "task": [4]})))


def test_a_line_missing_what_readers_count_by_or_with_a_negative_count_is_skipped_and_named(tmp_path):
    path, record, warned = _with_bad_lines(tmp_path, lambda episode: [
        {"type": "step", "step": 2},
        {"type": "step", "episode": 0, "step": -1},
        {k: v for k, v in episode.items() if k != "steps"},
        {**episode, "presses": -4}])
    assert warned == record.problems == [
        f"{path}:3: skipped a line: the step's 'episode' is missing, expected an integer",
        f"{path}:4: skipped a line: the step's 'step' is -1, expected 1 or more",
        f"{path}:5: skipped a line: the episode's 'steps' is missing, expected an integer",
        f"{path}:6: skipped a line: the episode's 'presses' is -4, expected 0 or more",
    ]


def test_a_byte_order_mark_is_read_past_and_a_binary_file_is_named_without_its_bytes(tmp_path):
    path = tmp_path / "bom.jsonl"
    path.write_bytes(b"\xef\xbb\xbf" + f"{HEADER}\n{STEP}\n".encode())
    assert len(read_session(path).steps) == 1
    binary = tmp_path / "photo.jsonl"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ValueError) as refused:
        read_session(binary)
    assert str(refused.value) == (f"{binary}:1: not a session record: expected a {FORMAT} header, "
                                  "got bytes that are not text")
