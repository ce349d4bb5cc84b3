"""``facevalue replay``: a record written by the live run's own code
(``LiveRun``, what ``facevalue run --user simulated`` and ``study run``
drive) shown again: what the live app showed at every step, seeking by
episode, pausing and stepping, blind records kept blind, a torn or
malformed record read to its last good line with one line for each
problem, in a real terminal too.

Snapshots: ``pytest tests/tui/test_replay.py --snapshot-update``; look at the
SVGs before committing them."""

from __future__ import annotations

import dataclasses
import itertools
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from facevalue.engine.names import AGENT_NAMES
from facevalue.engine.run.record import read_session
from tests.tui.conftest import ScriptedAgent, make_app
from tests.tui.test_app import until
from tests.tui.test_terminal import Terminal
from facevalue.tui.cli import main
from facevalue.tui.live_run import LiveRun
from facevalue.engine.run.live_config import Parts, RunConfig, build_agent
from facevalue.tui.replay_app import ReplayApp
from facevalue.tui.replay_run import Replay
from facevalue.tui.screens.help import HelpScreen
from facevalue.tui.widgets.episode_plot import EpisodePlot
from facevalue.tui.widgets.face_view import FaceView
from facevalue.tui.widgets.status_bar import StatusBar
from facevalue.tui.widgets.task_view import TaskView
from facevalue.tui.widgets.value_plot import ValuePlot

pytestmark = pytest.mark.usefixtures("in_tmp")

SIZES = [pytest.param((80, 24), id="80x24"), pytest.param((120, 40), id="120x40")]
STUDY = {"title": "a test study", "participant": "P01", "session": 1, "sessions": 2, "attempt": 1,
         "condition": "B", "config_sha256": "0" * 64}


def recorded(name: str = "test.jsonl", *, parts: Parts | None = None, study: dict | None = None,
             **options) -> Path:
    """A simulated user's whole session, recorded as ``facevalue run --user
    simulated`` records it (the scripted agent unless ``parts``), its steps
    0.3 s apart on a made-up clock."""
    options = {"user": "simulated", "episodes": 3, "seed": 0, **options}
    config = RunConfig(**options)
    if parts is None:
        parts = Parts(agent=ScriptedAgent(config.task), agent_name="scripted", blind=False,
                      rng=np.random.default_rng(config.seed))
    ticks = itertools.count()
    live = LiveRun(config, parts, record_name=name, clock=lambda: 1_800_000_000 + 0.3 * next(ticks), study=study)
    live.run_headless()
    return live.record_path


def study_parts(config_options: dict | None = None) -> Parts:
    """A study's condition B, as ``study run`` builds it, with the scripted agent."""
    config = RunConfig(user="simulated", agent="blind", **(config_options or {}))
    return Parts(agent=ScriptedAgent(config.task), agent_name="scripted", blind=True,
                 rng=np.random.default_rng(0), condition="B")


def replay_of(path: Path, **options) -> ReplayApp:
    options.setdefault("playing", False)
    options.setdefault("timer", False)
    return ReplayApp(Replay(read_session(path)), **options)


def screen_text(app) -> str:
    """Everything on screen and in the notices."""
    return app.export_screenshot() + " ".join(str(n.message) for n in app._notifications)


def said(app) -> list[str]:
    return [str(n.message) for n in app._notifications]


# --- what it shows ------------------------------------------------------------------


async def test_every_step_shows_what_the_live_session_showed():
    live_app = make_app(scripted=True, show_start=False, episodes=3)
    shown = []
    async with live_app.run_test(size=(100, 30)):
        while not live_app.session.finished:
            step = live_app.advance()
            shown.append((live_app.query_one(TaskView).state, live_app.query_one(FaceView).points, step))
        await live_app.settle()
        live_values = live_app.query_one(ValuePlot).snapshot()
        live_episodes = list(live_app.query_one(EpisodePlot).steps)
    app = replay_of(Path("sessions/test.jsonl"))
    async with app.run_test(size=(100, 30)):
        assert len(app.replay.steps) == len(shown)
        for count, (live_state, live_points, step) in enumerate(shown, start=1):
            app.go_to(count)
            state = app.query_one(TaskView).state
            # the grip the user wanted is known once a grasp of the object is in the record
            assert state.preferred in (None, live_state.preferred)
            assert state == dataclasses.replace(live_state, preferred=state.preferred, paused=True), count
            points = app.query_one(FaceView).points
            assert (points is None) == (live_points is None) and (
                points is None or np.allclose(points, live_points, atol=0.006))
        assert any(s.locked for s, _, _ in shown) and any(s.event == "feedback" for s, _, _ in shown)
        assert state.preferred == live_state.preferred  # the last step is a grasp
        await app.settle()
        steps, values, td_errors, presses, y_range, page = app.query_one(ValuePlot).snapshot()
        assert steps == live_values[0] and page == live_values[5] and y_range == live_values[4]
        assert np.allclose(values, live_values[1], atol=1e-6) and np.allclose(td_errors, live_values[2], atol=1e-6)
        assert [p[0] for p in presses] == [p[0] for p in live_values[3]]
        assert app.query_one(EpisodePlot).steps == live_episodes
        assert "the end of the record: 3 of 3 episodes" in said(app)[-1] and "complete" in said(app)[-1]


async def test_it_seeks_by_episode_and_the_plots_follow():
    path = recorded()
    episodes = [e["steps"] for e in read_session(path).episodes]
    app = replay_of(path)
    async with app.run_test(size=(80, 24)) as pilot:
        task, values, bars = app.query_one(TaskView), app.query_one(ValuePlot), app.query_one(EpisodePlot)
        assert (task.state.episode, task.state.step) == (1, 1) and values.steps == [1]
        await pilot.press("right")
        assert (task.state.episode, task.state.step) == (2, 1)
        assert app.replay.cursor == episodes[0] + 1 and bars.steps == episodes[:1]
        assert values.steps[-1] == episodes[0] + 1
        await pilot.press("n", "n", "n")
        assert (task.state.episode, task.state.step) == (2, 4)
        await pilot.press("right")
        assert (task.state.episode, task.state.step) == (3, 1) and bars.steps == episodes[:2]
        await pilot.press("right")  # there is no fourth
        assert task.state.episode == 3 and said(app)[-1] == "this is the record's last episode"
        await pilot.press("left", "left")  # back: the plots hold the first step only
        assert (task.state.episode, task.state.step) == (1, 1) and bars.steps == [] and values.steps == [1]
        await pilot.press("left")
        assert app.replay.cursor == 1 and said(app)[-1] == "this is the record's first episode"
        app.go_to(len(app.replay.steps))  # to the end, then p plays it from the start again
        await pilot.pause()
        assert app.paused and bars.steps == episodes and said(app)[-1].startswith("the end of the record")
        await pilot.press("p")
        assert not app.paused and app.replay.cursor == 0 and bars.steps == []


async def test_it_plays_at_the_recorded_pace_pauses_and_steps():
    # 12 episodes, four times the steps of 3: at 53 steps a second the record outlasts the
    # driver's wait after a key on a loaded machine (3 episodes could end first)
    path = recorded(step_seconds=0.3, episodes=12)
    app = replay_of(path, playing=True, timer=True, speed=16)  # 53 steps a second
    async with app.run_test(size=(80, 24)) as pilot:
        assert app._timer._interval == pytest.approx(0.3 / 16 * 3) and app._steps_a_tick == 3
        await until(pilot, lambda: app.replay.cursor >= 10)  # the timer moves on
        await pilot.press("n")  # playing: n is not a step, it says to pause first
        assert "press p to pause first" in said(app)[-1]
        await pilot.press("p")
        assert app.paused and "paused" in app.query_one(StatusBar).render().plain
        frozen = app.replay.cursor
        for _ in range(5):
            await pilot.pause(0.05)
        assert app.replay.cursor == frozen
        await pilot.press("n", "n")
        assert app.replay.cursor == frozen + 2 and app.query_one(TaskView).state.paused
        await pilot.press("minus", "minus")  # ×4: a step a tick, 75 ms apart
        assert app.speed == 4 and app._steps_a_tick == 1 and "×4" in app.query_one(StatusBar).render().plain
        await pilot.press("plus", "plus", "plus", "plus")
        assert app.speed == 64 and app._steps_a_tick == 11
        await pilot.press("space")  # space pauses and plays too
        # the end's notice is a message the app handles after the step that arrived
        # (no notice at all for a moment under load: the earlier ones timed out, the end's not yet shown)
        await until(pilot, lambda: app.replay.at_end and said(app)[-1:] != [] and said(app)[-1].startswith(
            "the end of the record"), limit=1000)
        assert app.paused and said(app)[-1].startswith("the end of the record: 12 of 12 episodes")


async def test_a_blind_run_replays_blind():
    path = recorded("blind.jsonl", parts=build_agent(RunConfig(user="simulated", agent="blind", episodes=2)),
                    agent="blind", episodes=2)
    record = read_session(path)
    assert record.header["agent"] == "blind" and record.end["agent"] in AGENT_NAMES  # it is in the file
    app = replay_of(path)
    async with app.run_test(size=(120, 40)) as pilot:
        for _ in range(3):
            await pilot.press("right")
        app.go_to(len(app.replay.steps))
        await pilot.press("question_mark")
        await app.settle()
        assert isinstance(app.screen, HelpScreen)
        text = screen_text(app) + app.screen.text
        assert "hidden (blind session)" in app.query_one(StatusBar).render().plain
        assert "the end of the record" in text and "facevalue replay: a recorded session" in text
        assert not [name for name in AGENT_NAMES if name in text]


async def test_a_study_record_replays_with_its_code_only():
    path = recorded("session1-B-attempt1.jsonl", parts=study_parts(), study=STUDY, agent="blind")
    assert read_session(path).header["agent"] == "B"
    app = replay_of(path, start=len(read_session(path).steps))
    async with app.run_test(size=(120, 40)):
        await app.settle()
        text, status = screen_text(app), app.query_one(StatusBar).render().plain
        assert "condition B (blind)" in status and "P01 (simulated user), session 1/2" in status
        assert "scripted" not in text and not [name for name in AGENT_NAMES if name in text]


async def test_a_pilots_records_replay_at_the_apps_pace():
    from facevalue.engine.experiments.executors import make_executor
    from facevalue.engine.experiments.pilot import PilotConfig, run_pilot

    config = PilotConfig(experiment="infinite", users=1, episodes=2, grips=(2,), record_dir="records")
    records = run_pilot(config, make_executor(1)).records
    assert len(records) == 3  # face-sarsa, task-sarsa and the oracle
    for path in records:
        record = read_session(path)
        app = ReplayApp(Replay(record), playing=False, timer=False, start=len(record.steps))
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            assert app.replay.step_seconds == 0.3  # it ran as fast as it could: shown at the app's pace
            assert record.header["agent"] in app.query_one(StatusBar).render().plain
            assert said(app) == [f"the end of the record: 2 of 2 episodes, {len(record.steps)} steps; "
                                 "the session was complete"]


@pytest.mark.parametrize("size", SIZES)
def test_replay_after_a_seek(snap_compare, size):
    path = recorded()

    async def run_before(pilot):
        await pilot.press("right")
        for _ in range(6):
            await pilot.press("n")
        await pilot.app.settle()
        await pilot.pause()

    assert snap_compare(replay_of(path), terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_replay_of_a_study_record_at_its_end(snap_compare, size):
    path = recorded("session1-B-attempt1.jsonl", parts=study_parts(), study=STUDY, agent="blind")

    async def run_before(pilot):
        await pilot.app.settle()
        await pilot.pause()

    app = replay_of(path, start=len(read_session(path).steps))
    assert snap_compare(app, terminal_size=size, run_before=run_before)


# --- bad records --------------------------------------------------------------------


def torn_copy(path: Path) -> tuple[Path, int, int]:
    """The record with one step line made malformed, and cut off in the
    middle of its last step line, as a writer killed then leaves it (no last
    episode line, no end line); with the numbers of those two lines."""
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    assert [json.loads(line)["type"] for line in lines[-3:]] == ["step", "episode", "end"]
    bad = 5
    lines[bad - 1] = lines[bad - 1].replace('"step":', '"step" ', 1)
    torn = path.with_name("torn.jsonl")
    torn.write_text("".join(lines[:-3]) + lines[-3][: len(lines[-3]) // 2], encoding="utf-8")
    return torn, bad, len(lines) - 2


async def test_a_torn_record_replays_every_good_line():
    original = read_session(recorded())
    path, bad, last = torn_copy(original.path)
    before = path.read_bytes()
    with pytest.warns(UserWarning) as caught:
        record = read_session(path)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 2 and messages[0].startswith(f"{path}:{bad}: skipped a malformed line (Expecting ':' "
                                                         "delimiter: line 1 column")
    assert messages[1] == (f"{path}:{last}: skipped a torn last line (the session was cut off while writing it; "
                           "expected a whole JSON object)")
    # every step but the malformed one (line 5: the fourth) and the torn last one
    good_steps = original.steps[: bad - 2] + original.steps[bad - 1: -1]
    app = ReplayApp(Replay(record), playing=False, timer=False)
    async with app.run_test(size=(80, 24)) as pilot:
        assert said(app) == [f"{messages[0]} (and 1 more, printed when you quit)"]
        app.go_to(len(app.replay.steps))
        await pilot.pause()
        assert app.replay.steps == good_steps
        assert app.query_one(EpisodePlot).steps == [e["steps"] for e in original.episodes[:2]]
        assert said(app)[-1] == (f"the end of the record: 2 of 3 episodes, {len(good_steps)} steps; it has no end "
                                 "line: the session was cut off (killed, or its terminal lost)")
    assert path.read_bytes() == before  # only read


async def test_stepping_onto_a_malformed_face_or_action_skips_the_line_and_names_it():
    """The issue's record: ``"landmarks": "hello"``, a ragged face and ``"action": 99``, stepped
    onto with n (FaceView raised ValueError: could not convert string to float: 'hello')."""
    path = recorded()
    lines = path.read_text(encoding="utf-8").splitlines()
    steps = [i for i, line in enumerate(lines) if json.loads(line)["type"] == "step"]
    for index, change in zip(steps[3:6], ({"landmarks": "hello"}, {"landmarks": [[1]] * 68}, {"action": 99})):
        lines[index] = json.dumps({**json.loads(lines[index]), **change, "face_present": True})
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        app = replay_of(path)
    async with app.run_test(size=(80, 24)) as pilot:
        for _ in range(8):
            await pilot.press("n")
        await pilot.pause()
        assert app.replay.cursor == 9 and len(app.replay.steps) == len(steps) - 3
        assert said(app)[0] == (f"{path}:{steps[3] + 1}: skipped a line: the step's 'landmarks' is \"hello\", "
                                "expected 68 points or null (and 2 more, printed when you quit)")
    assert app.return_code is None  # no crash: still running until q


@pytest.mark.parametrize("content, said_", [
    ('{"type":"header","format":"facevalue-session/1","task":{"grips":"four"}}\n',
     ":1: not a valid header: 'task.grips' is \"four\", expected an integer"),
    ('{"type":"step","episode":0,"step":1}\n', ":1: expected a facevalue-session/1 header, got"),
    ('{"type":"header","format":"facevalue-session/1","agent":"x","task":{"grips":4}}\n{"type":"step","epi',
     ": no step lines after the header: nothing to replay"),
    ('{"type":"header","format":"facevalue-session/1","agent":"x","task":{"answers":5}}\n'
     '{"type":"step","episode":0,"step":1}\n', ":1: the header's task has no 'grips': expected the grip-selection task"),
])
def test_a_record_that_cannot_be_replayed_is_one_line_and_kept(tmp_path, capsys, content, said_):
    path = tmp_path / "bad.jsonl"
    path.write_text(content, encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing is said but the one line
        assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"facevalue: {path}") and said_ in err and err.count("\n") == 1, err
    assert path.read_text(encoding="utf-8") == content


def test_bad_options_are_one_line(capsys):
    path = recorded()
    for args, words in [(("--speed", "0"), "--speed 0: expected 0.1 to 1000"),
                        (("--speed", "nan"), "--speed nan: expected"),
                        (("--episode", "9"), "--episode 9: not in sessions/test.jsonl; expected one of its episodes, 1 to 3"),
                        ((), "'facevalue replay' needs a terminal")]:  # pytest's stdout is not one
        assert main(["replay", str(path), *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, err
    assert main(["replay", "nowhere.jsonl"]) == 2
    assert "nowhere.jsonl: no such session file" in capsys.readouterr().err


def test_in_a_real_terminal_it_replays_a_torn_record_and_leaves_its_warnings(tmp_path):
    path, bad, last = torn_copy(recorded())
    t = Terminal(["replay", str(path), "--paused", "--episode", "2", "--speed", "64"], tmp_path, size=(80, 24))
    try:
        t.read_until("Episode 2/3")
        t.read_until("malformed")  # the notice (its words wrapped in its box)
        t.send("?")
        t.read_until("a blind record keeps its agent hidden")
        t.send("x")  # back: the screen is drawn again, its footer too
        t.read_until("Next episode")
        t.send("p")
        t.read_until("the end of the record: 2 of 3")
        t.send("q")
        after = t.read_until(f"warning: {path}:{last}: skipped a torn last line")  # left on the terminal
        assert f"warning: {path}:{bad}: skipped a malformed line" in after
        assert t.wait() == 0
    finally:
        if t.process.poll() is None:
            t.process.kill()
            t.process.wait()


def test_the_clock_is_the_records_own_pace_not_the_recording_machines():
    """A pilot's record, its steps a millisecond apart on the wall clock, showed 0:00/0:00 for a replay of
    25 s at ×1: the clock now counts the record's step time a step."""
    options = {"user": "simulated", "episodes": 3, "seed": 0, "step_seconds": 0.3}
    config = RunConfig(**options)
    parts = Parts(agent=ScriptedAgent(config.task), agent_name="scripted", blind=False, rng=np.random.default_rng(0))
    ticks = itertools.count()
    live = LiveRun(config, parts, record_name="fast.jsonl", clock=lambda: 1_800_000_000 + 0.001 * next(ticks))
    live.run_headless()
    replay = Replay(read_session(live.record_path))
    steps = len(replay.steps)
    assert steps > 60 and replay.elapsed() == f"0:00/0:{int(steps * 0.3):02d}"
    replay.cursor = 50
    assert replay.elapsed() == f"0:15/0:{int(steps * 0.3):02d}"


async def test_the_keys_reach_both_ends_of_speed_and_no_further(capsys):
    """--speed took 0.1 to 1000 while + and - stopped at ×0.25 and ×128."""
    from facevalue.tui.replay_app import SPEEDS

    app = replay_of(recorded(), speed=1)
    keys = len(SPEEDS)  # a key more than the whole ladder takes, either way (each key costs 70 ms here)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press(*["minus"] * keys)
        assert app.speed == 0.1 and "×0.1 " in app.query_one(StatusBar).render().plain
        await pilot.press(*["plus"] * keys)
        assert app.speed == 1000
        await pilot.press("question_mark")
        assert "faster / slower (×0.1 to ×1000)" in app.screen.query_one("Static").render().plain
    for speed, allowed in (("0.1", True), ("1000", True), ("0.09", False), ("1001", False)):
        main(["replay", "sessions/test.jsonl", "--speed", speed])
        err = capsys.readouterr().err
        assert ("expected 0.1 to 1000" in err) != allowed, (speed, err)  # allowed: only no terminal stops it


async def test_below_80x24_the_replay_waits_under_one_notice():
    from facevalue.tui.panels import TooSmallScreen
    from tests.tui.test_app import on_screen

    app = replay_of(recorded(), playing=True)
    async with app.run_test(size=(40, 12)) as pilot:
        await until(pilot, lambda: isinstance(app.screen, TooSmallScreen) and "resize" in on_screen(app))
        assert app.paused and on_screen(app) == ("facevalue replay resize to 80×24 this terminal is 40×12 the replay "
                                                 "waits; q quits")
        await pilot.press("right", "plus")  # not taken
        assert app.replay.cursor == 1 and app.speed == 1
        await pilot.resize_terminal(80, 24)
        await until(pilot, lambda: not isinstance(app.screen, TooSmallScreen))
        assert not app.paused  # playing again, where it was
        await pilot.resize_terminal(30, 30)
        await until(pilot, lambda: isinstance(app.screen, TooSmallScreen))
        await pilot.press("q")
        await until(pilot, lambda: not app.is_running)
