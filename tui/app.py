"""``facevalue run``: a live face-valuing session in the terminal.

One timer (``step_seconds``, 0.3 s as in the thesis) calls ``advance``,
which drives the engine's one step loop (``engine.run.session.Session.tick``)
and then updates the widgets that changed. A thread worker owns the camera
and the tracker and posts the newest face as a message that replaces a
stale queued one. A key press between two steps is the feedback for the
next step.
"""

from __future__ import annotations

import gc
import os
import select
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from rich.text import Text
from textual import events, on, work
from textual.app import App, ComposeResult, SystemCommand
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.css.query import NoMatches
from textual.message import Message
from textual.screen import Screen
from textual.widgets import Footer
from textual.worker import get_current_worker

from ..engine.run.session import Episode, Step
from ..engine.sensor import face_source as fs
from ..engine.sensor.status import FaceStatus
from .live_run import LiveRun, shown_path
from ..engine.run.live_config import Parts, RunConfig, build_agent
from .screens.consent import ConsentScreen
from .screens.help import HelpScreen
from .screens.quit import QuitScreen
from .screens.start import StartScreen
from .screens.summary import SummaryScreen, summary_text
from .widgets.episode_plot import EpisodePlot
from .widgets.face_view import FaceView
from .widgets.status_bar import StatusBar, StatusState
from .widgets.task_view import TaskState, TaskView
from .widgets.value_plot import ValuePlot

#: How each face status is shown (its words are the status's own label).
_FACE_STYLE = {FaceStatus.NO_CAMERA: "red", FaceStatus.RECONNECTING: "red"}


class FaceUpdate(Message):
    """The newest reading from the camera worker; a newer one replaces it in the queue."""

    def __init__(self, reading: fs.FaceReading) -> None:
        super().__init__()
        self.reading = reading

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, FaceUpdate)

#: The smallest terminal the layout shows whole in (app.tcss)
MIN_WIDTH, MIN_HEIGHT = 80, 24


def compose_panels(episodes: int, perfect_steps: int) -> ComposeResult:
    """The screen: the task and the face above the two plots, the status line
    and the footer (the live app's, and the replay's: ``tui.replay_app``)."""
    # The borders belong to the boxes, so a widget's update repaints its
    # content only (what goes over the wire at every step).
    with Horizontal(id="top"):
        with Vertical(id="task-box", classes="box"):
            yield TaskView(id="task")
        with Vertical(id="face-box", classes="box"):
            yield FaceView(id="face")
    with Horizontal(id="plots"):
        with Vertical(id="values-box", classes="box"):
            yield ValuePlot(id="values")
        with Vertical(id="episodes-box", classes="box"):
            yield EpisodePlot(episodes, perfect_steps, id="episodes")
    yield StatusBar(id="status")
    yield Footer()


def title_panels(app: App, task_label: str, perfect_steps: int) -> None:
    """The boxes' titles, once ``compose_panels``' widgets are mounted."""
    app.query_one("#task-box").border_title = f"task · {task_label}"
    app.query_one("#face-box").border_title = "face"
    app.query_one("#values-box").border_title = ValuePlot.TITLE
    app.query_one("#episodes-box").border_title = f"steps per episode [green]─ {perfect_steps}[/]"


async def settle_plots(app: App) -> None:
    """Waits until the plots have drawn every step so far (their rows are
    built in threads)."""
    import asyncio

    plots = [app.query_one(ValuePlot), app.query_one(EpisodePlot)]
    for _ in range(2000):
        if not any(plot.building for plot in plots):
            break
        await asyncio.sleep(0.005)


def terminal_hung_up() -> bool:
    """Whether the terminal on stdin hung up (a dropped SSH link) without a
    SIGHUP reaching the app."""
    poll = select.poll()
    poll.register(0, select.POLLIN)
    return any(flags & (select.POLLHUP | select.POLLERR | select.POLLNVAL) for _, flags in poll.poll(0))


class FaceValueApp(App[int]):
    """The app. ``face_source`` replaces the camera (tests, the bench);
    ``timer=False`` leaves stepping to the caller (``advance``, or ``n``);
    ``show_start=False`` starts the session at once. A study's session
    passes ``study`` (its record header's fields) and ``consent`` (the
    screen's title, session line, instructions and consent notice): the
    first screen is then the consent, and nothing is recorded before it."""

    CSS_PATH = "app.tcss"
    TITLE = "facevalue"
    ENABLE_COMMAND_PALETTE = True
    HORIZONTAL_BREAKPOINTS = [(0, "-narrow"), (110, "-wide")]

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
        self.use_timer = timer
        self.show_start = show_start
        self.show_timing = show_timing
        self.paused = True
        self._said_too_small = False
        self.reading: fs.FaceReading | None = None
        self._timer = None
        self._last_face_draw = 0.0
        self._summary: SummaryScreen | None = None
        self._holding = False
        self._hold_timer = None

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

    def _started_from(self) -> str:
        """What the agent was loaded with, for the start screen."""
        started = [f"{part} from {Path(getattr(self.config, f'load_{part}')).name}"
                   for part in ("agent", "critic") if part in self.parts.loaded]
        return f"\n       {', '.join(started)}" if started and not self.parts.blind else ""

    def on_mount(self) -> None:
        title_panels(self, self.task_config.label, self.task_config.perfect_steps)
        self.query_one(ValuePlot).on_rows = self._release_display
        if self.face_source is not None:
            self._watch_camera()
        if self.use_timer:
            self._timer = self.set_interval(self.config.step_seconds, self._on_timer, pause=True)
        if not self.is_headless and os.isatty(0):
            self.set_interval(1.0, self._check_terminal)
        self._show_idle()
        if self.show_start and self.consent is not None:
            self.push_screen(ConsentScreen(*self.consent), self._consented)
        elif self.show_start:
            sees_face = None if self.parts.blind else self.parts.sees_face
            self.push_screen(StartScreen(self.live.agent_label + self._started_from(), self.task_config.label,
                                         self.live.user_label(), self.config.episodes, self.task_config.max_steps,
                                         sees_face), self._started)
        else:
            self.begin()
            self.resume()

    def on_resize(self, event: events.Resize) -> None:
        small = event.size.width < MIN_WIDTH or event.size.height < MIN_HEIGHT
        if small and not self._said_too_small:
            self.notify(f"the terminal is {event.size.width}×{event.size.height}: facevalue needs "
                        f"{MIN_WIDTH}×{MIN_HEIGHT} to show everything", severity="warning", timeout=8)
        self._said_too_small = small  # said once each time it becomes too small

    def _consented(self, agreed: bool | None) -> None:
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
        face = None
        if self.face_source is not None and self.reading is not None and self.reading.points is not None:
            face = self.reading.points
        step = self.live.tick(face)
        self._hold_display()
        self.query_one(ValuePlot).add(self.total_steps, step.value, step.td_error, step.pressed)
        self._show(step)
        if session.finished:
            self._finish()
        return step

    # One frame per step: the widgets' updates wait for the value plot's rows
    # (built in a thread) so the terminal gets one update, one frame after the
    # rows are ready, not two frames apart. Never longer than HOLD_SECONDS.
    HOLD_SECONDS = 0.1

    def _hold_display(self) -> None:
        if self._holding or not self.threaded_plots:  # built in place: nothing to wait for
            return
        self._holding = True
        self._begin_batch()
        self._hold_timer = self.set_timer(self.HOLD_SECONDS, self._release_display)

    def _release_display(self) -> None:
        if not self._holding:
            return
        self._holding = False
        if self._hold_timer is not None:
            self._hold_timer.stop()
            self._hold_timer = None
        self._end_batch()
        self.screen.check_idle()

    def _finish(self) -> None:
        self.pause()
        self.live.close()
        self.query_one(StatusBar).show(self._status_state())  # "recorded in", not "recording to"
        self._summary = SummaryScreen(self._summary_text())
        self.push_screen(self._summary)

    def _summary_text(self) -> str:
        if self.parts.condition is not None:  # a study's: the code, never the agent
            agent, blind = f"condition {self.parts.condition} (hidden until the study is unblinded)", False
        else:
            agent, blind = self.parts.agent_name, self.parts.blind
        return summary_text(agent, blind, self.session.history,
                            self.task_config.perfect_steps, shown_path(self.live.record_path),
                            shown_path(self.live.saved_path))

    # --- drawing -------------------------------------------------------------

    def _task_state(self, step: Step | None) -> TaskState:
        env = self.session.env if self.session is not None else None
        c = self.task_config
        preferred, who = None, "you"
        if env is not None and env.episode >= 0:
            preferred = env.preferred_grip()
            who = "you" if self.user is None else "simulated user"
        event = ""
        if step is not None:
            if step.terminated:
                event = "grasp"
            elif step.truncated:
                event = "cut"
            elif step.pressed:
                event = "feedback"
        return TaskState(
            episode=(env.episode + 1) if env is not None and env.episode >= 0 else 0,
            episodes=self.config.episodes,
            step=env.steps if env is not None else 0,
            presses=env.presses if env is not None else 0,
            grips=c.grips, track_length=c.track_length,
            grip=env.grip if env is not None else 0,
            position=env.position if env is not None else 0,
            object=env.object if env is not None else 0,
            infinite=c.infinite,
            locked=bool(env.locked) if env is not None else False,
            last_action=step.action_name if step is not None else None,
            preferred=preferred, preferred_for=who, event=event,
            pending=self.live.pending_press, paused=self.paused and self.session is not None,
        )

    def _status_state(self) -> StatusState:
        path = self.live.record_path
        if path is not None:
            verb = "recording to" if self.live.recording else "recorded in"  # closed at the session's end
            record = f"{verb} {shown_path(path.parent)}/"
        elif self.config.record:
            record = f"records to {self.config.sessions_dir}/"
        else:
            record = "not recording"
        return StatusState(running=not self.paused, agent=self.live.agent_label,
                           user=self.live.user_label(short=True), record=record,
                           saved=self.live.saved_path is not None and not self.live.unsaved)

    def _face_status(self) -> Text:
        if self.face_source is None:
            if self.fallback:
                return Text.assemble(("no camera\n", "bold red"), ("simulated face", "dim"))
            return Text("simulated face", style="dim")
        r = self.reading
        if r is None:
            return Text("opening the camera…", style="yellow")
        if r.status == FaceStatus.TRACKING:
            if not self.show_timing:
                return Text("tracking", style="green")
            return Text(f"tracking {r.fps:.0f} fps\n{r.latency_ms:.0f} ms behind", style="green")
        status = FaceStatus(r.status)
        text, style = status.label, _FACE_STYLE.get(status, "yellow")
        if r.detail.startswith("camera stopped"):
            text, style = r.detail, "red"
        return Text(text, style=style)

    def _show(self, step: Step | None) -> None:
        self.query_one(TaskView).show(self._task_state(step))
        self.query_one(StatusBar).show(self._status_state())
        if step is not None:
            points = step.landmarks if step.face_present else None
            self.query_one(FaceView).show(points, self._face_status())

    def _show_idle(self) -> None:
        """Redraws after something other than a step (pause, a press, a save)."""
        step = self.session.last if self.session is not None else None
        task = self._task_state(None)
        if step is not None:
            task = self._task_state(step)
        self.query_one(TaskView).show(task)
        self.query_one(StatusBar).show(self._status_state())
        if step is None:
            self.query_one(FaceView).show(None, self._face_status())

    def _draw_live_face(self) -> None:
        """While paused or before the start: the camera's face, at most once a step."""
        now = time.monotonic()
        if now - self._last_face_draw < self.config.step_seconds:
            return
        self._last_face_draw = now
        r = self.reading
        self.query_one(FaceView).show(None if r is None else r.points, self._face_status())

    async def settle(self) -> None:
        """Waits until the plots have drawn every step so far: for tests and screenshots."""
        await settle_plots(self)

    # --- the camera ----------------------------------------------------------

    @work(thread=True, exclusive=True, exit_on_error=False, group="camera")
    def _watch_camera(self) -> None:
        worker = get_current_worker()
        source = self.face_source
        try:
            source.open()
            while not worker.is_cancelled:
                reading = source.read(timeout=0.5)
                if worker.is_cancelled:
                    break
                self.post_message(FaceUpdate(reading))
        except Exception as error:  # a broken camera or tracker: say so, keep the session
            detail = f"camera stopped: {error}".splitlines()[0]
            self.post_message(FaceUpdate(fs.FaceReading(None, FaceStatus.ENDED, detail)))
        finally:
            source.close()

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
            self._summary.update(self._summary_text())

    def action_help(self) -> None:
        if isinstance(self.screen, HelpScreen):
            return
        # the agent waits while the person reads: no steps they cannot see or press on
        running = self.session is not None and not self.session.finished and not self.paused
        if running:
            self.pause()
        self.push_screen(HelpScreen(), lambda _: self.resume() if running else None)

    def action_quit_session(self) -> None:
        if isinstance(self.screen, QuitScreen):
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

    def _check_terminal(self) -> None:
        """A terminal that hangs up without a SIGHUP reaching the app (run
        under make, or a dropped SSH link) leaves Textual's input thread
        spinning on it for ever: end the session as quitting does, record kept."""
        if terminal_hung_up():
            self.shutdown()

    def shutdown(self) -> None:
        """Closes the record and the camera, then exits."""
        self.live.close()
        self._stop_camera()
        self.exit(0)

    def on_unmount(self) -> None:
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
