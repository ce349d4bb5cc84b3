"""Steps per completed episode against the perfect agent's 11."""

from __future__ import annotations

from rich.text import Text
from textual.geometry import Size
from textual_plotext import PlotextPlot

from tui.widgets.changed_lines import ChangedLines


class EpisodePlot(ChangedLines, PlotextPlot):
    """``add`` a finished episode's steps; redrawn only when one finishes."""

    def __init__(self, episodes: int, perfect: int, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.episodes = episodes
        self.perfect = perfect
        self.steps: list[int] = []

    def on_mount(self) -> None:
        super().on_mount()
        self._replot()

    def add(self, steps: int) -> None:
        self.steps.append(steps)
        self._replot()

    def _replot(self) -> None:
        plt = self.plt
        plt.clear_data()
        plt.clear_figure()
        n = max(self.episodes, len(self.steps))
        if self.steps:
            plt.bar(list(range(1, len(self.steps) + 1)), self.steps, color="blue", width=0.6)
        plt.hline(self.perfect, color="green")
        plt.xlim(0.4, n + 0.6)
        top = max([self.perfect * 2, *self.steps])
        plt.ylim(0, top * 1.05)
        step = next(s for s in (5, 10, 20, 50, 100, 200, 500, 1000) if top / s <= 4)
        plt.yticks(list(range(0, top + 1, step)))
        ticks = list(range(1, n + 1)) if n <= 15 else list(range(1, n + 1, max(1, n // 8)))
        plt.xticks(ticks)
        plt.xlabel("episode")
        self.update_lines()

    def build_text(self, size: Size) -> Text:
        plt = self.plt
        plt.plotsize(size.width, size.height)
        plt._set_size(size.width, size.height)  # as PlotextPlot.render does (textual-plotext#5)
        plt.theme(self._get_plotext_theme_name(self.app.theme))
        return Text.from_ansi(plt.build(), no_wrap=True)
