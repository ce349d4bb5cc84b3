"""``facevalue run``: a live face-valuing session in the terminal.

One timer (``step_seconds``, 0.3 s as in the thesis) calls ``advance``,
which drives the engine's one step loop (``engine.run.session.Session.tick``)
and then updates the widgets that changed. A thread worker owns the camera
and the tracker and posts the newest face as a message that replaces a
stale queued one. A key press between two steps is the feedback for the
next step.

The run itself is ``tui.live_run``'s; what the widgets show of it,
``tui.live_states``; the camera's worker and message, ``tui.camera_feed``;
the panels (the replay's too), ``tui.panels``.
"""

from __future__ import annotations

import gc
import os
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from textual import events, on, work
from textual.app import App, ComposeResult, SystemCommand
from textual.binding import Binding
from textual.css.query import NoMatches
from textual.screen import Screen

from ..engine.run.live_config import Parts, RunConfig, build_agent
from ..engine.run.session import Episode, Step
from ..engine.sensor import face_source as fs
from ..engine.sensor.status import FaceStatus
from .camera_feed import FaceUpdate, read_camera
from .live_run import LiveRun, shown_path
from .live_states import face_status, live_summary, status_state, task_state
from .panels import (BREAKPOINTS, SizeGuard, compose_panels, end_on_signals, settle_plots, terminal_driver,
                     terminal_hung_up, title_panels)
from .screens.consent import ConsentScreen
from .screens.help import HelpScreen
from .screens.quit import QuitScreen
from .screens.start import StartScreen
from .screens.summary import SummaryScreen
from .widgets.channels_view import ChannelsView
from .widgets.episode_plot import EpisodePlot
from .widgets.face_view import FaceView
from .widgets.status_bar import StatusBar
from .widgets.task_view import TaskView
from .widgets.value_plot import ValuePlot


class FaceValueApp(SizeGuard, App[int]):
    """The app. ``face_source`` replaces the camera (tests, the bench);
    ``timer=False`` leaves stepping to the caller (``advance``, or ``n``);
    ``show_start=False`` starts the session at once. A study's session
    passes ``study`` (its record header's fields) and ``consent`` (the
    screen's title, session line, instructions and consent notice): the
    first screen is then the consent, and nothing is recorded before it."""

    CSS_PATH = "panels.tcss"
    TITLE = "facevalue"
    ENABLE_COMMAND_PALETTE = True
    HORIZONTAL_BREAKPOINTS = BREAKPOINTS

    BINDINGS = [
        Binding("space", "feedback", "Feedback"),
        Binding("enter", "feedback", "Feedback", show=False),
        Binding("p", "pause", "Pause"),
        Binding("n", "single_step", "Step"),
        Binding("s", "save", "Save agent"),
        Binding("question_mark", "help", "Help", key_display="?"),
        Binding("q", "quit_session", "Quit"),
        Binding("ctrl+q,ctrl+c", "quit_session", "Quit", show=False, priority=True),
    ]

    def __init__(
        self,
        config: RunConfig,
        *,
        parts: Parts | None = None,
        face_source: fs.FaceSource | None = None,
        timer: bool = True,
        show_start: bool = True,
        record_name: str | None = None,
        clock: Callable[[], float] = time.time,
        show_timing: bool = True,
        driver_class=None,
        threaded_plots: bool = True,
        study: dict | None = None,
        consent: tuple[str, str, str, str] | None = None,
        on_consent: Callable[[], None] | None = None,
        questionnaire=None,
        on_answers: Callable[[dict], None] | None = None,
    ) -> None:
        super().__init__(driver_class=driver_class)
        #: Build the plots' rows in a worker thread (False: on the event loop).
        self.threaded_plots = threaded_plots
        self.config = config
        self.task_config = config.task
        self.live = LiveRun(config, parts or build_agent(config), face_source, record_name, clock, study)
        self.consent = consent
        #: Whether the participant agreed to a study's session (a run needs no consent).
        self.consented = consent is None
        self._on_consent = on_consent
        #: A study's questions after a whole session (``engine.study.questionnaire``), and who takes the answers.
        self.questionnaire = questionnaire
        self._on_answers = on_answers
        self.refused: str | None = None
        self.use_timer = timer
        self.show_start = show_start
        self.show_timing = show_timing
        self.paused = True
        self.reading: fs.FaceReading | None = None
        self._timer = None
        self._last_face_draw = 0.0
        self._summary: SummaryScreen | None = None
        self._hold_timer = None  # while the display is held (one frame per step)
        #: The modalities' lines under the face (``None``: the face alone is read).
        self.channels_view: ChannelsView | None = None

    # what the run holds, under the names the widgets' code reads
    parts = property(lambda self: self.live.parts)
    session = property(lambda self: self.live.session)
    user = property(lambda self: self.live.user)
    fallback = property(lambda self: self.live.fallback)
    face_source = property(lambda self: self.live.face_source)
    total_steps = property(lambda self: self.live.total_steps)
    unsaved = property(lambda self: self.live.unsaved)
    pending_press = property(lambda self: self.live.pending_press)

    # --- layout --------------------------------------------------------------

    def compose(self) -> ComposeResult:
        yield from compose_panels(self.config.episodes, self.task_config.perfect_steps)

    def on_mount(self) -> None:
        title_panels(self, self.task_config.label, self.task_config.perfect_steps)
        if self.live.modalities:  # the body language under the face; with the face alone, the panel as it was
            self.query_one(FaceView).compact = True
            self.channels_view = ChannelsView(self.live.modalities, id="channels")
            self.query_one("#face-box").mount(self.channels_view)
        self.query_one(ValuePlot).on_rows = self._release_display
        # The episode plot is rebuilt in the step that ends an episode, on the
        # loop (2-4 ms), and shown in that step's frame: built in a thread, its
        # rows came after the frame and waited for Textual's next one (up to
        # 16.7 ms), and such steps took 35-40 ms (docs/results/speed.md).
        self.query_one(EpisodePlot).threaded = False
        if self.face_source is not None:
            self._watch_camera()
        if self.use_timer:
            self._timer = self.set_interval(self.config.step_seconds, self._on_timer, pause=True)
        if not self.is_headless and os.isatty(0):
            self.set_interval(1.0, self._check_terminal)
        end_on_signals(self, self.shutdown)
        self._show_idle()
        if self.show_start and self.consent is not None:
            self.push_screen(ConsentScreen(*self.consent), self._consented)
        elif self.show_start:
            sees_face = None if self.parts.blind else self.parts.sees_face
            self.push_screen(StartScreen(self.live.agent_label + self.live.started_from(), self.task_config.label,
                                         self.live.user_label(), self.config.episodes, self.task_config.max_steps,
                                         sees_face), self._started)
        else:
            self.begin()
            self.resume()
        self.guard_size(self.size)  # over the first screen

    def on_resize(self, event: events.Resize) -> None:
        self.guard_size(event.size)

    SIZE_WAITING = "the session waits"

    def hold_for_size(self) -> bool:
        """Below 80×24 the agent waits, as it does while the help is read: no steps the person cannot see."""
        running = self.session is not None and not self.session.finished and not self.paused
        if running:
            self.pause()
        return running

    def resume_after_size(self) -> None:
        self.resume()

    def _consented(self, agreed: bool | None) -> None:
        #: Why a study session could not start (no camera for the person), or ``None``.
        self.refused = self.live.refuses_start(self.reading) if agreed else None
        if self.refused is not None:  # before anything is written: no simulated user in the person's place
            self.consented = False
            self.exit(0)
            return
        self.consented = bool(agreed)
        if agreed and self._on_consent is not None:
            self._on_consent()
        self._started(agreed)

    def _started(self, start: bool | None) -> None:
        if not start:
            self.exit(0)
            return
        self.begin()
        self.resume()

    # --- the session ---------------------------------------------------------

    def begin(self) -> None:
        """Builds the session: a person on camera, or a simulated user."""
        if self.live.camera_missing(self.reading):
            self._stop_camera()
        self.live.begin(on_episode=self._on_episode,
                        on_record_error=lambda message, seconds: self.notify(message, severity="error",
                                                                             timeout=seconds))
        self._show_idle()
        self.refresh_bindings()  # the session's keys, hidden until now, are in the footer
        # What exists now (the app, its widgets, the agent) lives as long as the
        # session: out of the collector's sight, so that a full collection, which
        # came every ~30 steps and took 25-40 ms, only walks what steps allocate.
        gc.freeze()

    def _on_episode(self, episode: Episode) -> None:
        self.query_one(EpisodePlot).add(episode.steps)

    def _on_timer(self) -> None:
        if self._closing or self._closed:
            return
        try:
            if not self.paused:
                self.advance()
            elif self.face_source is not None:
                self._draw_live_face()
        except NoMatches:  # the app is closing: its widgets are gone
            self.paused = True

    def advance(self) -> Step | None:
        """One agent step: the engine's tick, then the widgets. Returns the step."""
        session = self.session
        if session is None or session.finished:
            return None
        self._hold_collector()
        try:
            face = channels = None
            if self.face_source is not None and self.reading is not None:
                face, channels = self.reading.points, getattr(self.reading, "channels", None)
            step = self.live.tick(face, channels)
            plot = self.query_one(ValuePlot)
            plot.add(self.total_steps, step.value, step.td_error, step.pressed)
            if plot.building:  # rebuilt in a thread: the step's frame waits for it
                self._hold_display()
            self._show(step)
            if session.finished:
                self._finish()
        finally:
            if self._hold_timer is None:  # else once the held frame is let go
                self._release_collector_after_frame()
        return step

    # The garbage collector waits while a step is drawn: a collection that
    # fell inside a step (a full one 25-40 ms, the youngest generations' up
    # to 15 ms, 1-3 ms in most steps) came after the frame it held up. It
    # is switched off from the step's start to its frame on the screen,
    # then on again, and what the step owes it is collected then, between
    # steps, by Python's own thresholds (the step's objects are still
    # counted). The plots' and the camera's threads wait for it the same way.
    _collector_held = False

    def _hold_collector(self) -> None:
        if gc.isenabled():  # not if something else switched it off: that one switches it on
            gc.disable()
            self._collector_held = True

    def _release_collector_after_frame(self) -> None:
        if self._collector_held and not self.call_after_refresh(self._release_collector):
            self._release_collector()  # the app is closing: no frame comes

    def _release_collector(self) -> None:
        if self._collector_held:
            self._collector_held = False
            gc.enable()

    # One frame per step: when the value plot is rebuilt (in a thread: a page
    # turn, wider axes), the widgets' updates wait for its rows so the
    # terminal gets one update, one frame after the rows are ready, not two
    # frames apart. Never longer than HOLD_SECONDS.
    HOLD_SECONDS = 0.1

    def _hold_display(self) -> None:
        if self._hold_timer is not None or not self.threaded_plots:  # built in place: nothing to wait for
            return
        self._begin_batch()
        self._hold_timer = self.set_timer(self.HOLD_SECONDS, self._release_display)

    def _release_display(self) -> None:
        if self._hold_timer is None:
            return
        self._hold_timer.stop()
        self._hold_timer = None
        self._end_batch()
        self.screen.check_idle()
        self._release_collector_after_frame()

    def _finish(self) -> None:
        self.pause()
        self.live.close()
        self.query_one(StatusBar).show(status_state(self.live, self.paused))  # "recorded in", not "recording to"
        if self.questionnaire is not None:  # the questions first, while the session is fresh
            from .screens.questionnaire import QuestionnaireScreen

            self.push_screen(QuestionnaireScreen(self.questionnaire, self.live.agent_label), self._answered)
            return
        self._show_summary()

    def _answered(self, answers: dict | None) -> None:
        if answers is not None and self._on_answers is not None:
            self._on_answers(answers)
        self._show_summary()

    def _show_summary(self) -> None:
        self._summary = SummaryScreen(live_summary(self.live))
        self.push_screen(self._summary)

    # --- drawing -------------------------------------------------------------

    def _show(self, step: Step | None) -> None:
        self.query_one(TaskView).show(task_state(self.live, step, self.paused))
        self.query_one(StatusBar).show(status_state(self.live, self.paused))
        if step is not None:
            points = step.landmarks if step.face_present else None
            self.query_one(FaceView).show(points, face_status(self.live, self.reading, self.show_timing))
            if self.channels_view is not None:
                self.channels_view.show(step.channels)

    def _show_idle(self) -> None:
        """Redraws after something other than a step (pause, a press, a save)."""
        step = self.session.last if self.session is not None else None
        self.query_one(TaskView).show(task_state(self.live, step, self.paused))
        self.query_one(StatusBar).show(status_state(self.live, self.paused))
        if step is None:
            self.query_one(FaceView).show(None, face_status(self.live, self.reading, self.show_timing))

    def _draw_live_face(self) -> None:
        """While paused or before the start: the camera's face, at most once a step."""
        now = time.monotonic()
        if now - self._last_face_draw < self.config.step_seconds:
            return
        self._last_face_draw = now
        r = self.reading
        self.query_one(FaceView).show(None if r is None else r.points, face_status(self.live, r, self.show_timing))
        if self.channels_view is not None and r is not None and self.live.person:
            self.channels_view.show(getattr(r, "channels", None))  # what the camera senses, before a step

    async def settle(self) -> None:
        """Waits until the plots have drawn every step so far: for tests and screenshots."""
        await settle_plots(self)

    # --- the camera ----------------------------------------------------------

    @work(thread=True, exclusive=True, exit_on_error=False, group="camera")
    def _watch_camera(self) -> None:
        read_camera(self.face_source, self.post_message)

    @on(FaceUpdate)
    def _face_update(self, message: FaceUpdate) -> None:
        first_no_camera = message.reading.status == FaceStatus.NO_CAMERA and (
            self.reading is None or self.reading.status != FaceStatus.NO_CAMERA)
        self.reading = message.reading
        if self.session is None and first_no_camera and self.config.user == "webcam":
            # before the start: say now that a simulated user will take over
            screen = self.screen
            if isinstance(screen, StartScreen):
                screen.set_user(f"a simulated user: {message.reading.detail or 'no camera'}")
        if self.paused or self.session is None:
            try:
                self._draw_live_face()
            except NoMatches:  # a frame that arrived while the app closes: nothing to draw on
                pass

    def _stop_camera(self) -> None:
        source, self.live.face_source = self.live.face_source, None
        self.workers.cancel_group(self, "camera")
        if source is not None:
            source.close()

    # --- actions -------------------------------------------------------------

    def pause(self) -> None:
        self.paused = True
        if self._timer is not None:
            self._timer.pause()
        self._show_idle()

    def resume(self) -> None:
        if self.session is None or self.session.finished:
            return
        self.paused = False
        if self._timer is not None:
            self._timer.resume()
        self._show_idle()

    def action_feedback(self) -> None:
        if self.session is None or self.session.finished:
            return
        self.live.pending_press = True
        self._show_idle()

    def action_pause(self) -> None:
        if self.session is None or self.session.finished:
            return
        if self.paused:
            self.resume()
        else:
            self.pause()

    def action_single_step(self) -> None:
        if self.session is None or self.session.finished:
            return
        if not self.paused:
            self.notify("'n' steps once while paused: press p to pause first", timeout=3)
            return
        self.advance()
        if not self.session.finished:
            self._show_idle()

    def action_save(self) -> None:
        if self.session is None:
            return
        try:
            message = self.live.save()
        except OSError as error:
            self.notify(f"could not save the agent: {error}", severity="error", timeout=10)
            return
        self.notify(message, timeout=6)
        self._show_idle()
        if self._summary is not None and self.screen is self._summary:
            self._summary.update(live_summary(self.live))

    def action_help(self) -> None:
        if isinstance(self.screen, HelpScreen):
            return
        # the agent waits while the person reads: no steps they cannot see or press on
        running = self.session is not None and not self.session.finished and not self.paused
        if running:
            self.pause()
        self.push_screen(HelpScreen(), lambda _: self.resume() if running else None)

    def action_quit_session(self) -> None:
        if isinstance(self.screen, QuitScreen):  # asked already: a second ctrl+c quits, as q there does
            self.screen.dismiss("quit")
            return
        if self.unsaved and self.total_steps > 0:
            was_paused = self.paused
            self.pause()

            def chosen(choice: str | None) -> None:
                if choice == "save":
                    self.action_save()
                    if not self.unsaved:
                        self.shutdown()
                elif choice == "quit":
                    self.shutdown()
                elif not was_paused:
                    self.resume()

            self.push_screen(QuitScreen(shown_path(self.live.record_path)), chosen)
        else:
            self.shutdown()

    def get_driver_class(self):
        return terminal_driver(super().get_driver_class())  # one that survives its terminal hanging up

    def _check_terminal(self) -> None:
        """A terminal that hangs up without a SIGHUP reaching the app (run
        under make, or a dropped SSH link) leaves Textual's input thread
        spinning on it for ever: end the session as quitting does, record kept."""
        if terminal_hung_up():
            self.shutdown()

    def shutdown(self, code: int = 0) -> None:
        """Closes the record and the camera, then exits (``code``: 128 + a signal that ended it)."""
        self.live.close()
        self._stop_camera()
        self.exit(return_code=code)

    def on_unmount(self) -> None:
        self._release_collector()
        self.live.close()
        self._stop_camera()

    def deliver_screenshot(self, filename: str | None = None, path: str | None = None,
                           time_format: str | None = None) -> str | None:
        """The palette's screenshot shows the face: like a record, it is
        written owner-only (0600) in the sessions folder (or ``path``), never
        in ~/Downloads unasked, and the path or the reason is said."""
        from textual._files import generate_datetime_filename

        folder = Path(path if path is not None else self.config.sessions_dir)
        target = folder / (filename or generate_datetime_filename(self.title, ".svg", time_format))
        try:
            folder.mkdir(mode=0o700, parents=True, exist_ok=True)
            fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                os.fchmod(f.fileno(), 0o600)  # a file that was there keeps no wider mode
                f.write(self.export_screenshot())
        except OSError as error:
            self.notify(f"could not save the screenshot as {target}: {error.strerror or error}", title="Screenshot",
                        severity="error", timeout=10)
            return None
        self.notify(f"saved the screenshot to {target} (readable by you only: it shows your face)",
                    title="Screenshot", timeout=6)
        return str(target)

    #: Keys that act on a running session: the start screen neither offers nor takes them.
    SESSION_ACTIONS = frozenset({"feedback", "pause", "single_step", "save"})

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if not self.size_allows(action):
            return False  # below 80×24: only quitting
        if action in self.SESSION_ACTIONS and self.session is None:
            return False  # out of the footer until the session begins
        return True

    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        yield SystemCommand("Feedback", "Tell the agent 'no, not that' (space)", self.action_feedback)
        yield SystemCommand("Pause / resume", "Stop or restart the agent's steps (p)", self.action_pause)
        yield SystemCommand("Single step", "One agent step while paused (n)", self.action_single_step)
        yield SystemCommand("Save agent", "Save the agent's weights (s)", self.action_save)
        yield SystemCommand("Help", "Keys and what the screen shows (?)", self.action_help)
        yield SystemCommand("Quit", "End the session (q)", self.action_quit_session)
        # Textual's own "Quit" would exit at once, past the unsaved-agent question
        yield from (command for command in super().get_system_commands(screen) if command.title != "Quit")

    async def action_quit(self) -> None:
        """Any other way Textual quits asks first too."""
        self.action_quit_session()
