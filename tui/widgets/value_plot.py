"""The agent's value estimate and TD error over the last steps, with the
feedback presses marked: what the agent expects of the user, and how
surprised it was."""

from __future__ import annotations

from collections import deque

from rich.text import Text
from textual.geometry import Size
from textual_plotext import PlotextPlot

from tui.widgets.changed_lines import ChangedLines


class ValuePlot(ChangedLines, PlotextPlot):
    """``add`` one step's value and TD error; the plot is redrawn once per add."""

    #: Steps shown: enough for a few episodes, few enough to stay fast.
    WINDOW = 120
    TITLE = "[cyan]value[/] · [yellow]TD error[/] · [red]✖ feedback[/]"

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.steps: deque[int] = deque(maxlen=self.WINDOW)
        self.values: deque[float] = deque(maxlen=self.WINDOW)
        self.td_errors: deque[float] = deque(maxlen=self.WINDOW)
        self.presses: deque[tuple[int, float]] = deque()

    def on_mount(self) -> None:
        super().on_mount()
        self._replot()

    def add(self, step: int, value: float, td_error: float, pressed: bool) -> None:
        self.steps.append(step)
        self.values.append(value)
        self.td_errors.append(td_error)
        if pressed:
            self.presses.append((step, value))
        while self.presses and self.presses[0][0] < self.steps[0]:
            self.presses.popleft()
        self._replot()

    def _replot(self) -> None:
        plt = self.plt
        plt.clear_data()
        plt.clear_figure()
        if not self.steps:
            plt.title("no steps yet")
            plt.xticks([])
            plt.yticks([])
        else:
            xs = list(self.steps)
            plt.plot(xs, list(self.values), marker="braille", color="cyan")
            plt.plot(xs, list(self.td_errors), marker="braille", color="yellow")
            if self.presses:
                px, py = zip(*self.presses)
                plt.scatter(list(px), list(py), marker="✖", color="red")
            low = min(min(self.values), min(self.td_errors), -1.0)
            high = max(max(self.values), max(self.td_errors), 0.2)
            plt.ylim(low, high)
            right = max(xs[0] + 10, xs[-1])
            plt.xlim(xs[0], right)
            plt.xticks(_ticks(xs[0], right, 5))
        self.update_lines()

    def build_text(self, size: Size) -> Text:
        plt = self.plt
        plt.plotsize(size.width, size.height)
        plt._set_size(size.width, size.height)  # as PlotextPlot.render does (textual-plotext#5)
        plt.theme(self._get_plotext_theme_name(self.app.theme))
        return Text.from_ansi(plt.build(), no_wrap=True)


def _ticks(low: int, high: int, n: int) -> list[int]:
    """About ``n`` whole-number ticks from ``low`` to ``high`` at a round step."""
    span = max(high - low, 1)
    step = next(s for s in (1, 2, 5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000, 5000, 10**9) if span / s <= n)
    first = -(-low // step) * step
    return list(range(first, high + 1, step))
