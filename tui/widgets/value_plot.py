"""The agent's value estimate and TD error over the last steps, with the
feedback presses marked: what the agent expects of the user, and how
surprised it was.

The axes move in pages, not every step: the x range is a page of
``WINDOW`` steps that turns over (keeping the last ``KEEP``) when it is
full, and the y range only widens, in round steps, within a page. Between
page turns a new step changes only the few lines its points land on, and
only those are sent to the terminal.
"""

from __future__ import annotations

import math

from textual_plotext import PlotextPlot

from .plot_lines import PlotLines, row_to_strip
from .value_canvas import ValueCanvas


class ValuePlot(PlotLines, PlotextPlot):
    """``add`` one step's value and TD error: drawn into the last build
    (``ValueCanvas``) while the axes stay, else rebuilt off the event loop."""

    #: Steps a page shows, and how many of them the next page keeps.
    WINDOW = 120
    KEEP = 30
    TITLE = "[cyan]value[/] · [yellow]TD error[/] · [red]✖ feedback[/]"

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.steps: list[int] = []
        self.values: list[float] = []
        self.td_errors: list[float] = []
        self.presses: list[tuple[int, float]] = []
        self.page = (1, self.WINDOW)
        self.y_range = (-1.0, 0.5)
        self._canvas: ValueCanvas | None = None

    def on_mount(self) -> None:
        super().on_mount()
        self._replot()

    def clear(self) -> None:
        """Back to no steps (a replay that seeks back adds them again)."""
        self.steps, self.values, self.td_errors, self.presses = [], [], [], []
        self.page = (1, self.WINDOW)
        self.y_range = (-1.0, 0.5)
        self._replot()

    def add(self, step: int, value: float, td_error: float, pressed: bool) -> None:
        if step > self.page[1]:  # turn the page
            start = step - self.KEEP
            self.page = (start, start + self.WINDOW - 1)
            keep = [i for i, s in enumerate(self.steps) if s >= start]
            first = keep[0] if keep else len(self.steps)
            self.steps, self.values, self.td_errors = self.steps[first:], self.values[first:], self.td_errors[first:]
            self.presses = [p for p in self.presses if p[0] >= start]
            # the new page's range holds the steps it keeps (they were cut off
            # at its edge), and is not widened again, a rebuild each, as they recur
            self.y_range = _widened((-1.0, 0.5), self.values + self.td_errors)
        self.steps.append(step)
        self.values.append(value)
        self.td_errors.append(td_error)
        if pressed:
            self.presses.append((step, value))
        self.y_range = _widened(self.y_range, (value, td_error))
        if not self._draw_step(step, value, td_error, pressed):
            self._replot()

    def _key(self, steps, page, y_range, size, theme) -> tuple:
        """What a build's axes and lines' colours (plotext's choice: known once there are steps) depend on."""
        return bool(steps), page, y_range, size, theme

    def capture(self, plt, snapshot, size, theme):
        steps, values, td_errors, presses, y_range, page = snapshot
        if not all(map(math.isfinite, values + td_errors)):
            return None  # plotext leaves gaps for these: only its full build draws them
        return ValueCanvas(plt, snapshot, self._key(steps, page, y_range, size, theme))

    def captured(self, kept) -> None:
        self._canvas = kept

    def _draw_step(self, step, value, td_error, pressed) -> bool:
        """The step drawn into the last build, if it was built for these axes
        and holds every step but this one."""
        canvas, size = self._canvas, self.content_size
        if (canvas is None or self.building or self._strips is None or self._rows_size != size
                or canvas.n != len(self.steps) - 1 or not (math.isfinite(value) and math.isfinite(td_error))
                or canvas.key != self._key(self.steps, self.page, self.y_range, size, self._theme())):
            return False
        rows, strips = list(self._rows), list(self._strips)
        for y in canvas.add(step, value, td_error, pressed):
            if y < len(rows):
                rows[y] = canvas.row(y)
                strips[y] = row_to_strip(rows[y], size.width)
        self._seq += 1
        self._applied = self._seq
        self._apply_rows(rows, strips, size)
        return True

    def _replot(self) -> None:
        self.update_rows()

    def snapshot(self):
        return (tuple(self.steps), tuple(self.values), tuple(self.td_errors), tuple(self.presses),
                self.y_range, self.page)

    def draw(self, plt, snapshot) -> None:
        steps, values, td_errors, presses, y_range, page = snapshot
        if steps:
            plt.plot(list(steps), list(values), marker="braille", color="cyan")
            plt.plot(list(steps), list(td_errors), marker="braille", color="yellow")
            if presses:
                px, py = zip(*presses)
                plt.scatter(list(px), list(py), marker="✖", color="red")
        plt.ylim(*y_range)
        plt.yticks(_yticks(*y_range))
        plt.xlim(*page)
        plt.xticks(_ticks(page[0], page[1], 5))


def _widened(y_range: tuple[float, float], values) -> tuple[float, float]:
    """``y_range`` widened, in round steps, to hold ``values``."""
    if not values:
        return y_range
    return min(y_range[0], _round_down(min(values))), max(y_range[1], _round_up(max(values)))


def _round_down(x: float) -> float:
    step = _nice(abs(x))
    return math.floor(x / step) * step


def _round_up(x: float) -> float:
    step = _nice(abs(x))
    return math.ceil(x / step) * step


def _nice(x: float) -> float:
    """A round step for a range reaching ``x``: 0.5 up to 2, then 1, 2, 5, 10..."""
    if x <= 2:
        return 0.5
    return 10 ** math.floor(math.log10(x)) * (1 if x < 20 else 2)


def nice_step(span: float, n: float, least: float = 1, mantissas: tuple = (1, 2, 2.5, 5)) -> float:
    """The smallest round step (1, 2, 2.5 or 5 times a power of ten, and no
    less than ``least``) that ``span`` needs at most ``n`` of: there is one
    for any span, however long the run (the fixed list of steps this
    replaced ran out at 10**9, and a long run's plot raised StopIteration)."""
    if not (math.isfinite(span) and span > 0):
        return least
    power = 10.0 ** math.floor(math.log10(span / max(n, 1)))
    for power in (power / 10, power, power * 10):
        for mantissa in mantissas:
            step = mantissa * power
            if step >= least and step == round(step, 6) and span / step <= n and (least < 1 or step % 1 == 0):
                return step
    return max(least, span)


def _ticks(low: int, high: int, n: int) -> list[int]:
    """About ``n`` whole-number ticks from ``low`` to ``high`` at a round step."""
    span = max(high - low, 1)
    step = round(nice_step(span, n))
    first = -(-low // step) * step
    return list(range(first, high + 1, step))


def _yticks(low: float, high: float) -> list[float]:
    """Round ticks from ``low`` to ``high``: four to eight of them."""
    span = high - low
    step = nice_step(span, 7, least=0.25)
    first = math.ceil(low / step) * step
    return [round(first + i * step, 6) for i in range(int((high - first) / step + 1e-9) + 1)]
