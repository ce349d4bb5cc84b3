"""Plotext output straight to Textual strips, sending only the rows that changed.

``Text.from_ansi`` and the generic text-to-lines path cost more than
plotext itself at 120x40; plotext's output is simple (runs of SGR codes,
text, reset), so it is parsed here into ``Strip``s once per rebuild, and
``render_line`` hands them over (Textual's line API). Rows are compared as
plotext wrote them, and only changed rows are marked dirty.
"""

from __future__ import annotations

import re
from functools import lru_cache

from rich.color import Color
from rich.segment import Segment
from rich.style import Style
from textual.geometry import Region
from textual.strip import Strip

_RUN = re.compile(r"((?:\x1b\[[0-9;]*m)*)([^\x1b]*)")
_SGR = re.compile(r"\x1b\[([0-9;]*)m")


@lru_cache(maxsize=512)
def _style(codes: str) -> Style:
    """The style that a run of SGR sequences sets (plotext's subset)."""
    color = bgcolor = None
    bold = None
    for sequence in _SGR.findall(codes):
        parts = [int(p) for p in sequence.split(";") if p]
        i = 0
        while i < len(parts):
            p = parts[i]
            if p in (38, 48) and i + 1 < len(parts):
                if parts[i + 1] == 5 and i + 2 < len(parts):
                    c, i = Color.from_ansi(parts[i + 2]), i + 3
                elif parts[i + 1] == 2 and i + 4 < len(parts):
                    c, i = Color.from_rgb(*parts[i + 2: i + 5]), i + 5
                else:
                    i += 1
                    continue
                if p == 38:
                    color = c
                else:
                    bgcolor = c
                continue
            if p == 0:
                color = bgcolor = bold = None
            elif p == 1:
                bold = True
            elif 30 <= p <= 37:
                color = Color.from_ansi(p - 30)
            elif 40 <= p <= 47:
                bgcolor = Color.from_ansi(p - 40)
            i += 1
    return Style(color=color, bgcolor=bgcolor, bold=bold)


def row_to_strip(row: str, width: int) -> Strip:
    segments = []
    for codes, text in _RUN.findall(row):
        if text:
            segments.append(Segment(text, _style(codes)))
    return Strip(segments).crop_extend(0, width, None)


class PlotLines:
    """Mixin for a ``PlotextPlot``: call ``update_rows()`` after changing the
    plot; rows are rebuilt at the widget's size and only changed ones repainted."""

    _rows: list[str] | None = None
    _strips: list[Strip] | None = None
    _rows_size = None

    def _build_rows(self, width: int, height: int) -> list[str]:
        plt = self.plt
        plt.plotsize(width, height)
        plt._set_size(width, height)  # as PlotextPlot.render does (textual-plotext#5)
        plt.theme(self._get_plotext_theme_name(self.app.theme))
        rows = plt.build().split("\n")
        return rows[:height] if height else rows

    def update_rows(self) -> None:
        if not self.is_mounted or not self.size:
            self._rows = None
            self.refresh()
            return
        size = self.content_size
        rows = self._build_rows(size.width, size.height)
        old, same = self._rows, self._rows_size == size
        strips = self._strips if (same and old is not None and len(old) == len(rows)) else None
        new_strips = []
        changed = []
        for y, row in enumerate(rows):
            if strips is not None and old[y] == row:
                new_strips.append(strips[y])
            else:
                new_strips.append(row_to_strip(row, size.width))
                changed.append(Region(0, y, size.width, 1))
        self._rows, self._strips, self._rows_size = rows, new_strips, size
        if strips is None:
            self.refresh()
        elif changed:
            self.refresh(*changed)

    def render_line(self, y: int) -> Strip:
        size = self.content_size
        if self._strips is None or self._rows_size != size:
            self._rows = self._build_rows(size.width, size.height)
            self._strips = [row_to_strip(row, size.width) for row in self._rows]
            self._rows_size = size
        if 0 <= y < len(self._strips):
            return self._strips[y]
        return Strip.blank(size.width)
