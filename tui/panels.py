"""The screen the live app (``tui.app``) and the replay (``tui.replay_app``)
both show: its panels and their titles (styled by panels.tcss, both apps'
stylesheet), the smallest terminal it fits, the wait for the plots to draw,
and the check for a terminal that hung up."""

from __future__ import annotations

import asyncio
import select
import signal
from collections.abc import Callable

from textual.app import App, ComposeResult
from textual.containers import Horizontal, Vertical
from textual.geometry import Size
from textual.screen import Screen
from textual.widgets import Footer, Static

from .widgets.episode_plot import EpisodePlot
from .widgets.face_view import FaceView
from .widgets.status_bar import StatusBar
from .widgets.task_view import TaskView
from .widgets.value_plot import ValuePlot

#: The smallest terminal the layout shows whole in (panels.tcss)
MIN_WIDTH, MIN_HEIGHT = 80, 24
#: Both apps' ``HORIZONTAL_BREAKPOINTS``: panels.tcss widens the face at 110 columns.
BREAKPOINTS = [(0, "-narrow"), (110, "-wide")]


def compose_panels(episodes: int, perfect_steps: int) -> ComposeResult:
    """The screen: the task and the face above the two plots, the status line
    and the footer."""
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


def too_small(size: Size) -> str | None:
    """What to tell a terminal of ``size`` that the layout does not fit in
    (``None``: it fits)."""
    if size.width < MIN_WIDTH or size.height < MIN_HEIGHT:
        return (f"the terminal is {size.width}×{size.height}: facevalue needs "
                f"{MIN_WIDTH}×{MIN_HEIGHT} to show everything")
    return None


class TooSmallScreen(Screen[None]):
    """All a terminal below ``MIN_WIDTH``×``MIN_HEIGHT`` shows: where the
    panels, a dialog and the footer would overflow it or be cut (the face
    panel ran off a 40×12 terminal's edge, the first screen lost "enter
    start" and the footer "q Quit"), one line to resize it, its size, and
    what waits. It goes once the terminal fits, whatever was shown under it
    comes back. Its notices wait under it too (panels.tcss)."""

    def __init__(self, waiting: str) -> None:
        super().__init__()
        self.waiting = waiting

    def compose(self) -> ComposeResult:
        yield Static(self._text(self.app.size), id="too-small")

    def _text(self, size: Size) -> str:
        return (f"[b]resize to {MIN_WIDTH}×{MIN_HEIGHT}[/b]\n"
                f"this terminal is {size.width}×{size.height}\n[dim]{self.waiting}; q quits[/dim]")

    def show(self, size: Size) -> None:
        self.query_one("#too-small", Static).update(self._text(size))

    def on_screen_resume(self) -> None:
        # back on top (a quit dialog over it was answered "stay") in a terminal that fits by now
        if too_small(self.app.size) is None:
            self.dismiss()


class SizeGuard:
    """Both apps' ``TooSmallScreen``: over whatever is shown while the
    terminal is below 80×24 (``guard_size``, at the start and at each
    resize), with only the app's quit keys taken meanwhile. An app says what
    waits (``SIZE_WAITING``) and holds its steps while it is shown:
    ``hold_for_size`` pauses and says whether it was running, and
    ``resume_after_size`` goes on where it was."""

    SIZE_WAITING = "it waits"
    #: The actions the app still takes under the screen: its ways to quit.
    SIZE_ACTIONS = frozenset({"quit", "quit_session", "quit_replay"})
    _too_small: TooSmallScreen | None = None
    _held_for_size = False

    _covering = False

    def guard_size(self, size: Size) -> None:
        shown = self._too_small
        if too_small(size) is not None:
            if shown is not None:
                shown.show(size)
            elif not self._covering:  # after the screens pushed meanwhile (the first one's), so over them
                self._covering = True
                self.call_after_refresh(self._cover)
        elif shown is not None and self.screen is shown:  # else it goes when it is on top again
            shown.dismiss()

    def _cover(self) -> None:
        self._covering = False
        if self._too_small is None and too_small(self.size) is not None:
            self._held_for_size = self.hold_for_size()
            self._too_small = TooSmallScreen(self.SIZE_WAITING)
            self.push_screen(self._too_small, self._fits_again)

    def _fits_again(self, _=None) -> None:
        self._too_small = None
        if self._held_for_size:
            self._held_for_size = False
            self.resume_after_size()

    def size_allows(self, action: str) -> bool:
        return self._too_small is None or action in self.SIZE_ACTIONS

    def hold_for_size(self) -> bool:
        return False

    def resume_after_size(self) -> None:
        pass


async def settle_plots(app: App) -> None:
    """Waits until the plots have drawn every step so far (their rows are
    built in threads)."""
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


class _TerminalOutput:
    """The terminal as Textual's writer thread writes to it: once a write
    fails (the terminal hung up, EIO), the rest is dropped. The thread died
    on the error, and the app's next 30 writes (a few frames, or its own
    shutdown's) filled its queue and held the event loop for ever."""

    def __init__(self, file) -> None:
        self._file, self.gone = file, False

    def write(self, text: str) -> None:
        if not self.gone:
            try:
                self._file.write(text)
            except (OSError, ValueError):
                self.gone = True

    def flush(self) -> None:
        if not self.gone:
            try:
                self._file.flush()
            except (OSError, ValueError):
                self.gone = True

    def __getattr__(self, name: str):
        return getattr(self._file, name)


def terminal_driver(driver: type) -> type:
    """``driver`` (an app's ``get_driver_class()``), and in place of Textual's
    Linux driver one that survives its terminal hanging up: output dropped
    (``_TerminalOutput``), and input ended in the app's check of the terminal
    (Textual's input thread raised EIO and the app panicked: status 1, and a
    traceback printed to the dead terminal, which failed again)."""
    from textual.drivers.linux_driver import LinuxDriver

    if driver is not LinuxDriver:
        return driver

    class TerminalDriver(LinuxDriver):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self._file = _TerminalOutput(self._file)

        def run_input_thread(self) -> None:
            try:
                super().run_input_thread()
            except OSError:
                if not terminal_hung_up():
                    raise
                # nothing more to read: the app ends as its check of the terminal (or a SIGHUP) has it
                check = getattr(self._app, "_check_terminal", None)
                if check is not None:
                    self._app.call_later(check)

    return TerminalDriver


#: The signals that end an app as quitting does: the terminal restored, the
#: record closed. Killed by Python's default SIGTERM, the terminal stayed on
#: the alternate screen with its echo off; by SIGHUP (a dropped SSH link), the
#: record had no end line.
ENDING_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


def end_on_signals(app: App, end: Callable[[int], None]) -> None:
    """``end(128 + signal)`` on the app's event loop when SIGTERM, SIGINT or
    SIGHUP comes, in place of the command line's own handlers while the app
    runs (a terminal app only: a headless one is a test's, whose signals are
    its own)."""
    if app.is_headless:
        return
    loop = asyncio.get_running_loop()
    for number in ENDING_SIGNALS:
        loop.add_signal_handler(number, end, 128 + number)
