"""Steps per completed episode against the perfect agent's 11."""

from __future__ import annotations

from textual_plotext import PlotextPlot

from .plot_lines import PlotLines
from .value_plot import _ticks, nice_step


class EpisodePlot(PlotLines, PlotextPlot):
    """``add`` a finished episode's steps; redrawn only when one finishes."""

    def __init__(self, episodes: int, perfect: int, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.episodes = episodes
        self.perfect = perfect
        self.steps: list[int] = []

    def on_mount(self) -> None:
        super().on_mount()
        self._replot()

    def clear(self) -> None:
        """Back to no episodes (a replay that seeks back adds them again)."""
        self.steps = []
        self._replot()

    def add(self, steps: int) -> None:
        self.steps.append(steps)
        self._replot()

    def _replot(self) -> None:
        self.update_rows()

    def snapshot(self):
        return tuple(self.steps), self.content_size.width

    def draw(self, plt, snapshot) -> None:
        steps, width = snapshot
        n = max(self.episodes, len(steps))
        if steps:
            plt.bar(list(range(1, len(steps) + 1)), list(steps), color="blue", width=0.6)
        plt.hline(self.perfect, color="green")
        plt.xlim(0.4, n + 0.6)
        top = max([self.perfect * 2, *steps])
        plt.ylim(0, top * 1.05)
        step = round(nice_step(top, 4, least=5, mantissas=(1, 2, 5)))
        plt.yticks(list(range(0, top + 1, step)))
        plt.xticks(_ticks(1, n, max(2, min(n, (width - 6) // 4, 8))))
        plt.xlabel("episode")
