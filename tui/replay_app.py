"""``facevalue replay``: a recorded session, shown again in the live app's
screen (its widgets, its layout), with no camera and no agent.

One timer (the session's step time over ``--speed``) moves a ``Replay``'s
cursor on; every move, a step or a seek, goes through ``go_to``, which adds
the steps between to the plots (from the start again when it goes back) and
draws the last one.
"""

from __future__ import annotations

import math
import os

from rich.text import Text
from textual.app import App, ComposeResult
from textual.binding import Binding

from .console import REPLAY_SPEEDS
from .panels import (BREAKPOINTS, SizeGuard, compose_panels, end_on_signals, settle_plots, terminal_driver,
                     terminal_hung_up, title_panels)
from .replay_run import Replay
from .screens.help import REPLAY_HELP, HelpScreen
from .widgets.episode_plot import EpisodePlot
from .widgets.face_view import FaceView
from .widgets.status_bar import StatusBar, StatusState
from .widgets.task_view import TaskState, TaskView, step_event
from .widgets.value_plot import ValuePlot

#: Speeds the keys step through, from the slowest ``--speed`` to the fastest
#: (which may be any number between).
SPEEDS = REPLAY_SPEEDS
#: The shortest interval of the timer: faster, and a tick moves on several steps.
MIN_INTERVAL = 0.05


def task_state(replay: Replay, paused: bool) -> TaskState:
    """What the task panel shows of the replay's last step shown."""
    task, step = replay.task, replay.step
    if step is None:
        return TaskState(episode=0, episodes=replay.episodes, step=0, presses=0, grips=task.grips,
                         track_length=task.track_length, grip=0, position=0, object=0,
                         infinite=task.infinite, locked=False)
    return TaskState(
        episode=step["episode"] + 1, episodes=replay.episodes, step=step["step"],
        presses=replay.presses(replay.cursor - 1), grips=task.grips, track_length=task.track_length,
        grip=step.get("grip", 0), position=step.get("position", 0), object=step.get("object", 0),
        infinite=task.infinite, locked=replay.locked(step), last_action=step.get("action_name"),
        preferred=replay.preferred.get(step.get("object")), preferred_for=replay.preferred_for,
        event=step_event(step.get("terminated"), step.get("truncated"), step.get("pressed")),
        paused=paused)


def face_shown(replay: Replay) -> tuple[list | None, Text]:
    """The face panel's points and status for the replay's last step shown."""
    step = replay.step
    points = step.get("landmarks") if step is not None and step.get("face_present") else None
    if step is None:
        return None, Text("not started", style="dim")
    if points is None:
        return None, Text("no face this step", style="yellow")
    return points, Text("as the agent got it", style="green")


class ReplayApp(SizeGuard, App[int]):
    """``timer=False`` leaves moving on to the caller (``go_to``, or ``n``);
    ``playing``: start at once (else paused); ``start``: how many steps are
    shown at the start (default: the first one)."""

    CSS_PATH = "panels.tcss"
    TITLE = "facevalue replay"
    # the palette's screenshot would keep a face where Textual puts it, not owner-only
    ENABLE_COMMAND_PALETTE = False
    HORIZONTAL_BREAKPOINTS = BREAKPOINTS

    BINDINGS = [
        Binding("p,space", "pause", "Pause"),
        Binding("n", "single_step", "Step"),
        Binding("left", "episode(-1)", "Previous", key_display="←"),
        Binding("right", "episode(1)", "Next episode", key_display="→"),
        Binding("plus,equals_sign", "speed(1)", "Faster", key_display="+"),
        Binding("minus", "speed(-1)", "Slower", key_display="-"),
        Binding("question_mark", "help", "Help", key_display="?"),
        Binding("q", "quit_replay", "Quit"),
        Binding("ctrl+q,ctrl+c", "quit_replay", "Quit", show=False, priority=True),
    ]

    def __init__(self, replay: Replay, *, speed: float = 1.0, playing: bool = True, start: int = 1,
                 timer: bool = True, driver_class=None) -> None:
        super().__init__(driver_class=driver_class)
        self.replay = replay
        self.speed = speed
        self.paused = not playing
        self.use_timer = timer
        self._start = start
        self._timer = None
        self._steps_a_tick = 1

    def compose(self) -> ComposeResult:
        yield from compose_panels(self.replay.episodes, self.replay.task.perfect_steps)

    def on_mount(self) -> None:
        title_panels(self, self.replay.task.label, self.replay.task.perfect_steps)
        self.query_one("#face-box").border_title = "face · recorded"
        self._set_timer()
        if not self.is_headless and os.isatty(0):
            self.set_interval(1.0, self._check_terminal)
        end_on_signals(self, lambda code: self.exit(return_code=code))
        self.go_to(self._start)
        problems = self.replay.record.problems
        if problems:  # each one line; all of them are printed again when the replay ends
            more = f" (and {len(problems) - 1} more, printed when you quit)" if len(problems) > 1 else ""
            self.notify(problems[0] + more, severity="warning", timeout=15)
        self.guard_size(self.size)

    def on_resize(self, event) -> None:
        self.guard_size(event.size)

    SIZE_WAITING = "the replay waits"

    def hold_for_size(self) -> bool:
        playing = not self.paused
        if playing:
            self.pause()
        return playing

    def resume_after_size(self) -> None:
        self.resume()

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        return self.size_allows(action)

    # --- moving on ------------------------------------------------------------------

    def _set_timer(self) -> None:
        if not self.use_timer:
            return
        if self._timer is not None:
            self._timer.stop()
        interval = self.replay.step_seconds / self.speed
        self._steps_a_tick = max(1, math.ceil(MIN_INTERVAL / interval))
        self._timer = self.set_interval(interval * self._steps_a_tick, self._on_timer, pause=self.paused)

    def _on_timer(self) -> None:
        if self.paused or self._closing or self._closed:
            return
        self.go_to(self.replay.cursor + self._steps_a_tick)

    def go_to(self, target: int) -> None:
        """Shows the first ``target`` steps: the plots hold them, the task and
        the face are the last one's. At the record's end the replay pauses."""
        replay = self.replay
        target = max(0, min(target, len(replay.steps)))
        values, episodes = self.query_one(ValuePlot), self.query_one(EpisodePlot)
        if target < replay.cursor or target == 0:  # back: the plots are built again from the start
            values.clear()
            episodes.clear()
            replay.cursor = 0
            for line in replay.episodes_ending(0):
                episodes.add(line["steps"])
        arrived = target == len(replay.steps) and target != replay.cursor
        with self.batch_update():
            for index in range(replay.cursor, target):
                step = replay.steps[index]
                if replay.plotted(step):
                    values.add(index + 1, step["value"], step["td_error"], bool(step.get("pressed")))
                for line in replay.episodes_ending(index + 1):
                    episodes.add(line["steps"])
            replay.cursor = target
            if arrived:
                self.paused = True
                if self._timer is not None:
                    self._timer.pause()
                self.notify(replay.end_text(), timeout=10)
            self._show()

    def _show(self) -> None:
        replay = self.replay
        self.query_one(TaskView).show(self._task_state())
        self.query_one(StatusBar).show(StatusState(
            running=not self.paused, agent=replay.agent_label, user=replay.user_label,
            record=f"replay ×{self.speed:g} {replay.elapsed()} {replay.shown_path}"))
        self.query_one(FaceView).show(*face_shown(replay))

    def _task_state(self) -> TaskState:
        return task_state(self.replay, self.paused)

    async def settle(self) -> None:
        """Waits until the plots have drawn every step so far: for tests and screenshots."""
        await settle_plots(self)

    # --- actions ----------------------------------------------------------------------

    def pause(self) -> None:
        self.paused = True
        if self._timer is not None:
            self._timer.pause()
        self._show()

    def resume(self) -> None:
        if self.replay.at_end:  # played to the end: again from the start
            self.go_to(0)
        self.paused = False
        if self._timer is not None:
            self._timer.resume()
        self._show()

    def action_pause(self) -> None:
        if self.paused:
            self.resume()
        else:
            self.pause()

    def action_single_step(self) -> None:
        if not self.paused:
            self.notify("'n' steps once while paused: press p to pause first", timeout=3)
            return
        if self.replay.at_end:
            self.notify(self.replay.end_text(), timeout=6)
            return
        self.go_to(self.replay.cursor + 1)

    def action_episode(self, delta: int) -> None:
        target = self.replay.episode_target(delta)
        if target is None:
            where = "first" if delta < 0 else "last"
            self.notify(f"this is the record's {where} episode", timeout=3)
            return
        self.go_to(target)

    def action_speed(self, direction: int) -> None:
        faster = [s for s in SPEEDS if s > self.speed]
        slower = [s for s in SPEEDS if s < self.speed]
        if direction > 0 and faster:
            self.speed = faster[0]
        elif direction < 0 and slower:
            self.speed = slower[-1]
        else:
            return
        self._set_timer()
        self._show()

    def action_help(self) -> None:
        if isinstance(self.screen, HelpScreen):
            return
        playing = not self.paused
        if playing:
            self.pause()
        self.push_screen(HelpScreen(REPLAY_HELP), lambda _: self.resume() if playing else None)

    def action_quit_replay(self) -> None:
        self.exit(0)  # a replay writes nothing: nothing to ask

    async def action_quit(self) -> None:
        self.exit(0)

    def get_driver_class(self):
        return terminal_driver(super().get_driver_class())  # one that survives its terminal hanging up

    def _check_terminal(self) -> None:
        if terminal_hung_up():
            self.exit(0)
