"""The app driven as a person would (App.run_test): feedback, pause and
single step, save, quit, and the record it leaves."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import numpy as np
import pytest

from facevalue.engine.run.record import read_session
from tests.tui.conftest import make_app, no_camera_app, person_app
from facevalue.tui.camera_feed import FaceUpdate
from facevalue.tui.live_states import face_status
from facevalue.engine.sensor.face_source import FaceReading
from facevalue.tui.screens.quit import QuitScreen
from facevalue.tui.screens.summary import SummaryScreen

pytestmark = pytest.mark.usefixtures("in_tmp")

RECORD = Path("sessions/test.jsonl")


async def start_paused(pilot) -> None:
    await pilot.press("enter")
    await pilot.press("p")
    assert pilot.app.paused


async def until(pilot, condition, limit: int = 400) -> None:
    """Waits, by polling, for ``condition``: never a timed assertion, a bound
    on how long a broken app may keep the test waiting."""
    for _ in range(limit):
        if condition():
            return
        await pilot.pause(0.02)
    raise AssertionError("condition never became true")


async def test_feedback_press_is_the_next_steps_reward_and_locks_the_agent():
    app = person_app()  # a person: no presses but ours
    async with app.run_test(size=(80, 24)) as pilot:
        await start_paused(pilot)
        steps = []
        for _ in range(60):  # until the agent has left the station
            await pilot.press("n")
            steps.append(app.session.last)
            if app.session.env.position > 0:
                break
        assert app.session.env.position > 0
        assert all(s.reward == 0.0 and not s.pressed for s in steps)
        down = app.task_config.down
        await pilot.press("space")
        assert app.pending_press and app.total_steps == len(steps)  # nothing happens until the next step
        await pilot.press("n")
        step = app.session.last
        assert step.pressed and step.reward == -1.0
        assert step.available == [down] and step.action == down
        assert not app.pending_press
        # and the lock holds until the station
        while app.session.env.position > 0:
            await pilot.press("n")
            assert app.session.last.available == [down]
            assert app.session.last.reward == 0.0
        await pilot.press("n")
        assert len(app.session.last.available) == app.task_config.grips + 1


async def test_enter_is_feedback_too():
    app = person_app()
    async with app.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n")
        await pilot.press("enter")
        await pilot.press("n")
        assert app.session.last.pressed and app.session.last.reward == -1.0


#: The real timer's step where a test runs it. Textual's pilot waits after
#: each key until the app is idle, at most a second, twice; a step's redraw
#: takes some 30 ms of CPU, so at 0.01 s a step the app never idled and
#: every key pressed while the timer ran took 2 s.
TIMER_STEP = 0.1


async def no_step_for_a_while(pilot) -> None:
    """Five steps' time, in which a running timer would have stepped."""
    for _ in range(5):
        await pilot.pause(TIMER_STEP)


async def test_pause_and_single_step_with_the_real_timer():
    app = make_app(timer=True, step_seconds=TIMER_STEP)
    async with app.run_test() as pilot:
        await pilot.press("enter")
        assert not app.paused
        await until(pilot, lambda: app.total_steps >= 3)  # the timer steps
        await pilot.press("p")
        assert app.paused
        frozen = app.total_steps
        await no_step_for_a_while(pilot)
        assert app.total_steps == frozen  # paused: the timer does nothing
        await pilot.press("n")
        assert app.total_steps == frozen + 1
        await pilot.press("n")
        assert app.total_steps == frozen + 2
        await pilot.press("p")
        assert not app.paused
        await pilot.press("n")  # running: n is not a step (it says to pause first)
        await until(pilot, lambda: app.total_steps > frozen + 2)


async def test_quit_writes_the_record_after_asking():
    app = make_app()
    async with app.run_test() as pilot:
        await start_paused(pilot)
        for _ in range(7):
            await pilot.press("n")
        await pilot.press("q")
        assert isinstance(app.screen, QuitScreen)
        await pilot.press("n")  # stay
        assert not isinstance(app.screen, QuitScreen) and app.is_running
        await pilot.press("q")
        await pilot.press("y")
    assert app.return_code == 0
    record = read_session(RECORD)
    assert record.header["agent"] == "face-sarsa" and record.header["user"]["kind"] == "simulated"
    assert len(record.steps) == 7
    assert [s["step"] for s in record.steps] == list(range(1, 8))  # one episode, not finished
    assert stat.S_IMODE(os.stat(RECORD).st_mode) == 0o600
    assert record.problems == []


async def test_a_second_ctrl_c_in_the_question_quits():
    """It did nothing: the dialog took only s, y, q, n and esc."""
    for second in ("ctrl+c", "ctrl+q"):
        app = make_app()
        async with app.run_test() as pilot:
            await start_paused(pilot)
            await pilot.press("n", "n")
            await pilot.press("ctrl+c")
            assert isinstance(app.screen, QuitScreen)
            await pilot.press(second)
            await until(pilot, lambda: not app.is_running)
        assert app.return_code == 0 and len(read_session(RECORD).steps) == 2  # quit without saving, record kept
        assert app.live.outcome().saved_path is None
        RECORD.unlink()


async def test_every_quit_asks_while_the_agent_is_unsaved():
    """The palette once offered Textual's own Quit too, which exited at
    once and lost the agent."""
    app = make_app()
    async with app.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n")
        quits = [c for c in app.get_system_commands(app.screen) if c.title == "Quit"]
        assert len(quits) == 1
        quits[0].callback()
        await pilot.pause()
        assert isinstance(app.screen, QuitScreen)
        await pilot.press("n")  # stay
        await app.run_action("quit")  # Textual's action, as bound elsewhere
        await pilot.pause()
        assert isinstance(app.screen, QuitScreen) and app.is_running
        await pilot.press("n")


async def test_the_help_pauses_a_running_session_and_closing_it_resumes():
    app = make_app(timer=True, step_seconds=TIMER_STEP)
    async with app.run_test() as pilot:
        await pilot.press("enter")
        await until(pilot, lambda: app.total_steps >= 2)
        await pilot.press("question_mark")
        assert app.paused
        frozen = app.total_steps
        await no_step_for_a_while(pilot)
        assert app.total_steps == frozen
        await pilot.press("x")
        assert not app.paused
        await until(pilot, lambda: app.total_steps > frozen)
        await pilot.press("p")
        await pilot.press("question_mark")
        await pilot.press("x")
        assert app.paused  # paused before the help: still paused after it


async def test_save_then_quit_without_asking(tmp_path):
    app = make_app(agent="face-ac")
    async with app.run_test() as pilot:
        await start_paused(pilot)
        for _ in range(3):
            await pilot.press("n")
        await pilot.press("s")
        assert not app.unsaved
        for part in ("agent", "critic"):
            path = Path(f"sessions/test-{part}.npz")
            assert path.is_file() and stat.S_IMODE(os.stat(path).st_mode) == 0o600
        await pilot.press("q")  # saved: no question
    assert app.return_code == 0
    # the saved critic loads into a new actor-critic session (the transfer of chapter 6)
    from facevalue.engine.run.live_config import RunConfig, build_agent

    parts = build_agent(RunConfig(agent="face-ac", user="simulated", load_critic="sessions/test-critic.npz"))
    assert np.array_equal(parts.agent.learner.critic.weights, app.parts.agent.learner.critic.weights)


async def test_a_face_sarsa_saves_the_critic_it_learned_beside_it_and_a_new_session_is_shaped_by_it():
    app = make_app()  # the default agent, face-sarsa (tuned)
    async with app.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n", "space", "n", "n")  # a press: the critic learns something
        await pilot.press("s")
        await pilot.press("q")
    assert Path("sessions/test-critic.npz").is_file()
    from facevalue.engine.run.live_config import RunConfig, build_agent

    parts = build_agent(RunConfig(user="simulated", load_critic="sessions/test-critic.npz"))
    learner = parts.agent.learner
    assert np.abs(app.parts.agent.learner.critic.weights).sum() > 0
    assert learner.shaping and np.array_equal(learner.critic.weights, app.parts.agent.learner.critic.weights)
    assert not app.parts.agent.learner.shaping  # the critic only learned beside the first session's Sarsa
    with pytest.raises(ValueError, match="needs --variant tuned"):
        RunConfig(user="simulated", variant="thesis", load_critic="sessions/test-critic.npz")
    with pytest.raises(ValueError, match="cannot be blind"):
        RunConfig(user="simulated", agent="blind", load_critic="sessions/test-critic.npz")
    # into an agent it does not fit: the message says how the file was made
    with pytest.raises(ValueError, match="saved by face-sarsa with --agent face-sarsa --grips 4 --objects 4 --variant tuned"):
        build_agent(RunConfig(agent="face-ac", user="simulated", load_critic="sessions/test-critic.npz"))
    again = make_app(load_critic="sessions/test-critic.npz")
    async with again.run_test():
        text = str(again.screen.query_one("#start-text").render())
        assert "critic from test-critic.npz" in text


async def test_save_and_quit_from_the_question():
    app = make_app()
    async with app.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n", "q", "s")
    assert Path("sessions/test-agent.npz").is_file()
    assert len(read_session(RECORD).steps) == 1


async def test_quit_from_the_start_screen_leaves_no_record():
    app = make_app()
    async with app.run_test() as pilot:
        await pilot.press("q")
    assert app.return_code == 0 and not RECORD.exists()


async def test_the_end_shows_the_summary_and_the_record_is_complete():
    app = make_app(episodes=2, agent="task-sarsa", population="clean", grips=2, objects=2)
    async with app.run_test() as pilot:
        await start_paused(pilot)
        while not app.session.finished:
            app.advance()
        await pilot.pause()
        assert isinstance(app.screen, SummaryScreen)
        await pilot.press("space", "n")  # nothing more happens
        assert app.total_steps == sum(e.steps for e in app.session.history)
        await pilot.press("q", "y")
    record = read_session(RECORD)
    assert len(record.episodes) == 2 and len(record.steps) == app.total_steps


async def test_blind_hides_the_agent_until_the_end():
    app = make_app(agent="blind", episodes=1, population="clean", grips=2, objects=1)
    async with app.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n")
        name = app.parts.agent_name
        assert app.query_one("StatusBar").state.agent == "hidden (blind session)"
        assert name not in str(app.query_one("StatusBar").render())
        while not app.session.finished:
            app.advance()
        await pilot.pause()
        assert name in app.screen.text  # revealed in the summary
        await pilot.press("q", "y")
    record = read_session(RECORD)
    # the header does not give the agent away; the end line names it
    assert record.header["agent"] == "blind" and record.header["blind"]
    assert record.end["agent"] == name


async def test_no_camera_falls_back_to_a_simulated_user():
    app = no_camera_app()
    async with app.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n")
        assert app.user is not None and app.fallback == "no camera at /dev/video0"
        assert "no camera" in app.query_one("StatusBar").state.user
    assert read_session(RECORD).header["fallback"] == "no camera at /dev/video0"


async def test_a_person_on_camera_gets_the_camera_face():
    app = person_app()
    async with app.run_test() as pilot:
        await until(pilot, lambda: app.reading is not None and app.reading.points is not None)
        await start_paused(pilot)
        await pilot.press("n")
        step = app.session.last
        assert app.user is None and step.face_present
        assert np.allclose(step.landmarks, app.reading.points)
        # the person is told their grip; the agent is not
        assert app.query_one("TaskView").state.preferred_for == "you"


async def test_a_camera_that_reports_no_camera_before_the_start_means_a_simulated_user():
    app = person_app()
    async with app.run_test() as pilot:
        app._stop_camera()
        # the stopped worker may still hand over the frame it was reading, which
        # would replace this reading in the queue (a failure seen under load)
        await until(pilot, lambda: all(worker.is_finished for worker in app.workers if worker.group == "camera"))
        await pilot.pause()
        app.post_message(FaceUpdate(FaceReading(None, "no-camera", "camera 0 is busy")))
        await until(pilot, lambda: app.reading is not None and app.reading.status == "no-camera")
        await start_paused(pilot)
        assert app.user is not None and app.fallback == "camera 0 is busy"


def test_face_updates_replace_stale_ones():
    a, b = FaceUpdate(FaceReading(None, "no-face")), FaceUpdate(FaceReading(None, "tracking"))
    assert a.can_replace(b) and b.can_replace(a)
    from textual.message import Message

    assert not a.can_replace(Message())


async def test_resizing_redraws_every_widget_at_the_new_size():
    app = make_app()
    async with app.run_test(size=(80, 24)) as pilot:
        await start_paused(pilot)
        for _ in range(5):
            await pilot.press("n")
        plot = app.query_one("ValuePlot")
        narrow = plot.content_size.width
        await pilot.resize_terminal(120, 40)
        await pilot.pause()
        await pilot.press("n")
        await app.settle()
        await pilot.pause()
        assert plot.content_size.width > narrow
        assert all(strip.cell_length == plot.content_size.width for strip in plot._strips)
        assert len(plot._strips) == plot.content_size.height
        assert app.screen.has_class("-wide")
        await pilot.resize_terminal(60, 20)  # smaller than anyone should use: still no crash
        await pilot.press("n")
        await app.settle()
        await pilot.pause()
        assert app.is_running


async def test_help_from_the_start_screen_and_back():
    app = make_app()
    async with app.run_test() as pilot:
        await pilot.press("question_mark")
        assert type(app.screen).__name__ == "HelpScreen"
        await pilot.press("x")  # any key
        assert type(app.screen).__name__ == "StartScreen" and app.session is None


async def test_the_help_scrolls_at_80x24_and_any_other_key_closes_it():
    """(At 80×16, where it was tested, a terminal below 80×24 shows only the resize notice now.)"""
    app = make_app()
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.press("question_mark")
        box = app.screen.query_one("#help-box")
        assert box.max_scroll_y > 0  # the text is longer than the box
        await pilot.press("end")
        await pilot.pause()
        assert type(app.screen).__name__ == "HelpScreen" and box.scroll_y == box.max_scroll_y
        await pilot.press("up")
        await pilot.pause()
        assert box.scroll_y < box.max_scroll_y
        await pilot.press("x")
        assert type(app.screen).__name__ == "StartScreen"


async def test_the_command_palette_lists_the_actions():
    app = make_app()
    async with app.run_test() as pilot:
        titles = [c.title for c in app.get_system_commands(app.screen)]
        for title in ("Feedback", "Pause / resume", "Single step", "Save agent", "Help", "Quit"):
            assert title in titles


async def test_blind_with_a_saved_agent_runs_that_agent_still_hidden():
    first = make_app(agent="task-ac")
    async with first.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n", "n", "s", "q")
    from facevalue.engine.run.live_config import RunConfig, build_agent

    parts = build_agent(RunConfig(agent="blind", user="simulated", load_agent="sessions/test-agent.npz"))
    assert parts.agent_name == "task-ac" and parts.blind
    assert np.array_equal(parts.agent.learner.theta, first.parts.agent.learner.theta)


async def test_a_camera_that_breaks_is_reported_and_the_session_goes_on():
    from facevalue.engine.sensor.face_source import StandInCamera

    def broken(i):
        if i >= 3:
            raise OSError("device unplugged")
        from tests.tui.conftest import still_face

        return still_face(i)

    app = make_app(user="webcam", face_source=StandInCamera(broken, fps=0))
    async with app.run_test() as pilot:
        await until(pilot, lambda: app.reading is not None and app.reading.status == "ended")
        assert "device unplugged" in app.reading.detail
        await start_paused(pilot)
        await pilot.press("n")
        assert app.session.last is not None and not app.session.last.face_present
        assert "device unplugged" in str(face_status(app.live, app.reading, app.show_timing))


def on_screen(app) -> str:
    """The screen's text, as a terminal shows it."""
    import html
    import re

    texts = re.findall(r"<text[^>]*>(.*?)</text>", app.export_screenshot(), flags=re.S)
    return " ".join(html.unescape(" ".join(texts)).split())


async def test_below_80x24_one_screen_says_to_resize_and_nothing_else():
    """At 40×12 the face panel ran off the right edge, the first screen lost "enter start" and the footer
    "q Quit"; a toast said facevalue needs 80×24 over it all."""
    from facevalue.tui.panels import TooSmallScreen
    from facevalue.tui.screens.start import StartScreen

    app = make_app()
    async with app.run_test(size=(40, 12)) as pilot:
        await until(pilot, lambda: isinstance(app.screen, TooSmallScreen) and "resize" in on_screen(app))
        # all of it (the screenshot's title, then the screen): no panel, dialog or footer beside it
        assert on_screen(app) == "facevalue resize to 80×24 this terminal is 40×12 the session waits; q quits"
        assert not app._notifications  # no toast over it
        await pilot.press("space", "enter", "question_mark")  # nothing but quitting is taken
        assert isinstance(app.screen, TooSmallScreen) and app.session is None
        await pilot.resize_terminal(70, 30)
        await pilot.pause()
        assert "this terminal is 70×30" in on_screen(app)
        await pilot.resize_terminal(80, 24)  # fits: the first screen again, as it was
        await until(pilot, lambda: isinstance(app.screen, StartScreen))
        await pilot.press("enter")
        await until(pilot, lambda: app.session is not None and not app.paused)
        await pilot.press("p", "n", "n", "p")  # two steps (no timer here), and running: unsaved
        await pilot.resize_terminal(79, 24)  # a session that becomes too small waits, and goes on after
        await until(pilot, lambda: isinstance(app.screen, TooSmallScreen))
        assert app.paused and "the session waits" in on_screen(app)
        await pilot.resize_terminal(120, 40)
        await until(pilot, lambda: not isinstance(app.screen, TooSmallScreen))
        assert not app.paused
        await pilot.resize_terminal(60, 20)
        await until(pilot, lambda: isinstance(app.screen, TooSmallScreen))
        await pilot.press("ctrl+c")  # quitting still asks, over it
        await until(pilot, lambda: isinstance(app.screen, QuitScreen))
        await pilot.resize_terminal(80, 24)
        await pilot.press("n")  # stay: it fits by now, so the session's screen, not the notice
        await until(pilot, lambda: not isinstance(app.screen, (QuitScreen, TooSmallScreen)))
        await until(pilot, lambda: not app.paused)
    app = make_app()
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        assert not isinstance(app.screen, TooSmallScreen)


def test_the_sensor_is_named_for_what_it_reads(tmp_path):
    from facevalue.engine.sensor.face_source import TrackerSource

    assert TrackerSource(0).describe == "camera 0"
    assert TrackerSource(str(tmp_path)).describe == f"images in {tmp_path}"
    assert TrackerSource(str(tmp_path / "me.mp4")).describe == f"video {tmp_path / 'me.mp4'}"


async def test_a_screenshot_of_the_face_is_owner_only_in_the_sessions_folder(tmp_path):
    """Textual's own wrote 0644 into ~/Downloads, and failed unsaid when it was missing."""
    folder = tmp_path / "sessions"
    app = make_app(sessions_dir=str(folder))
    async with app.run_test() as pilot:
        await start_paused(pilot)
        [command] = [c for c in app.get_system_commands(app.screen) if "screenshot" in c.title.lower()]
        command.callback()  # as the palette runs it
        await until(pilot, lambda: any(folder.glob("*.svg")))
        [saved] = folder.glob("*.svg")
        assert stat.S_IMODE(saved.stat().st_mode) == 0o600 and "<svg" in saved.read_text()
        await until(pilot, lambda: any(str(saved) in str(n.message) for n in app._notifications))
        (tmp_path / "file").write_text("")
        assert app.deliver_screenshot(path=str(tmp_path / "file")) is None
        await until(pilot, lambda: any(f"could not save the screenshot as {tmp_path / 'file'}" in str(n.message)
                                       for n in app._notifications))


async def test_the_start_screen_offers_only_the_keys_it_takes():
    """Its footer offered p and s, and the keys did nothing there."""
    app = make_app()
    async with app.run_test() as pilot:
        await pilot.pause()

        def offered():  # the footer's: it is the main screen's, under the start screen
            return {b.binding.action for b in app.screen_stack[0].active_bindings.values() if b.binding.show}

        assert offered() & {"pause", "save", "feedback", "single_step"} == set()
        await pilot.press("enter")
        await until(pilot, lambda: app.session is not None)
        await until(pilot, lambda: {"pause", "save", "feedback", "single_step"} <= offered())


def test_blind_is_not_picked_from_the_seed():
    from facevalue.engine.run.live_config import RunConfig, build_agent

    names = {build_agent(RunConfig(agent="blind", user="simulated", seed=0)).agent_name for _ in range(30)}
    assert len(names) > 1  # four agents, 30 draws: all the same by chance has p = 4 · 4**-30


async def test_a_blind_session_quit_early_names_its_agent_and_its_saved_file_does_not():
    from facevalue.engine.learning.agents.io import read_metadata
    from facevalue.engine.run.live_config import RunConfig, build_agent

    app = make_app(agent="blind", episodes=3)
    async with app.run_test() as pilot:
        await start_paused(pilot)
        await pilot.press("n", "n", "s", "q", "y")
    name = app.parts.agent_name
    assert f"the blind session's agent was {name}" in app.live.outcome().lines()
    saved = app.live.outcome().saved_path
    meta = read_metadata(saved)[0]
    assert meta["agent"] == "blind" and name not in str(meta)
    # loaded blind again, the file's weights tell which agent it holds
    again = build_agent(RunConfig(agent="blind", user="simulated", load_agent=str(saved)))
    assert again.agent_name == name and again.blind
