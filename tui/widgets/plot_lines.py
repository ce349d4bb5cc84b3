"""Plotext output straight to Textual strips, built off the event loop,
sending only the rows that changed.

``Text.from_ansi`` and the generic text-to-lines path cost more than
plotext itself at 120x40; plotext's output is simple (runs of SGR codes,
text, reset), so it is parsed here into ``Strip``s once per rebuild, and
``render_line`` hands them over (Textual's line API). Rows are compared as
plotext wrote them, and of a changed row only the span of cells that
changed is marked dirty.
"""

from __future__ import annotations

import math
import re
import threading
from functools import lru_cache
from importlib.metadata import version

from rich.color import Color
from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip

from textual.geometry import Region

from .changed_lines import changed_span



def hd_group(x, y, xf, yf):
    """plotext 5.3.2's ``_utility.hd_group`` (braille and HD markers: which
    dots of which cell each point lights), with the same result, in half the
    time: it built a dot matrix for every point, not for every cell, and this
    is a third of a value plot's rebuild. Its quirk is kept: every point's dot
    is placed with the last point's marker factors."""
    from plotext._utility import numerical, transpose

    xfm, yfm = max(xf), max(yf)
    xfi, yfi = xf[-1], yf[-1]
    shape, keys = {}, []
    for xi, yi, cols, rows in zip(x, y, xf, yf):
        key = (xi // xfm if numerical(xi) else xi, yi // yfm if numerical(yi) else yi)
        keys.append(key)
        shape[key] = (rows, cols)  # a cell's matrix is its last point's size
    cells = {key: [[0] * cols for _ in range(rows)] for key, (rows, cols) in shape.items()}
    for xi, yi, key in zip(x, y, keys):
        if numerical(key[0]) and numerical(key[1]):
            cells[key][math.floor(yi % yfi)][math.floor(xi % xfi)] = 1
    xs, ys = transpose(cells.keys(), 2)
    return xs, ys, [tuple(v for row in reversed(rows) for v in row) for rows in cells.values()]


import plotext._utility  # noqa: E402

#: plotext's own, which ``hd_group`` replaces in the version it was checked against (tests/tui/test_widgets.py)
PLOTEXT_HD_GROUP = plotext._utility.hd_group
if version("plotext") == "5.3.2":
    plotext._utility.hd_group = hd_group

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


def row_cells(row: str) -> list:
    """A row as ``(char, codes)`` cells (plotext writes one cell a character)."""
    return [(ch, codes) for codes, text in _RUN.findall(row) for ch in text]


def row_to_strip(row: str, width: int) -> Strip:
    """One plotext row as a strip of ``width`` cells. Blanks take the style
    of what precedes them when the background is the same (a space shows no
    foreground), and equal neighbours merge: fewer style changes, fewer
    escape codes on the wire."""
    texts: list[str] = []
    styles: list[Style] = []
    for codes, text in _RUN.findall(row):
        if not text:
            continue
        style = _style(codes)
        if styles and (style == styles[-1] or (text.isspace() and style.bgcolor == styles[-1].bgcolor)):
            texts[-1] += text
        else:
            texts.append(text)
            styles.append(style)
    return Strip([Segment(t, st) for t, st in zip(texts, styles)]).crop_extend(0, width, None)


class PlotLines:
    """Mixin for a ``PlotextPlot``. A subclass implements ``snapshot()`` (its
    data, copied) and ``draw(plt, snapshot)``; ``update_rows()`` after a change
    builds the rows in a worker thread, so plotext's ~10 ms never holds the
    event loop, and the newest build is applied on the loop, repainting only
    the rows that changed. One build thread per plot at a time; a build asked
    for while one runs replaces any older one still waiting."""

    _rows: list[str] | None = None
    _strips: list[Strip] | None = None
    _rows_size = None
    _job = None
    _building = False
    _seq = 0
    _applied = 0
    _lock = None
    _worker_plt = None
    #: Called on the loop after the newest rows are in place (the app uses it
    #: to paint a step's widgets in one frame).
    on_rows = None
    #: Build in a worker thread; ``None``: as the app's ``threaded_plots`` says.
    threaded: bool | None = None

    def snapshot(self):  # pragma: no cover - each plot's own
        raise NotImplementedError

    def draw(self, plt, snapshot) -> None:  # pragma: no cover - each plot's own
        raise NotImplementedError

    @property
    def building(self) -> bool:
        """Whether a build is running or waiting (tests wait for it to end)."""
        return self._building

    def _rows_for(self, plt, snapshot, width: int, height: int, theme: str) -> list[str]:
        plt.clear_data()
        plt.clear_figure()
        self.draw(plt, snapshot)
        plt.plotsize(width, height)
        plt._set_size(width, height)  # as PlotextPlot.render does (textual-plotext#5)
        plt.theme(theme)
        rows = plt.build().split("\n")
        return rows[:height] if height else rows

    def _theme(self) -> str:
        return self._get_plotext_theme_name(self.app.theme)

    def update_rows(self) -> None:
        if not self.is_mounted or not self.size or self._strips is None:
            self._rows = self._strips = None  # built where it is first drawn
            self.refresh()
            return
        if self._lock is None:
            self._lock = threading.Lock()
        self._seq += 1
        job = (self._seq, self.snapshot(), self.content_size, self._theme())
        threaded = self.threaded if self.threaded is not None else getattr(self.app, "threaded_plots", True)
        if not threaded:  # on the loop (the bench compares; the live app's episode plot)
            self._apply(*self._build(self.plt, job))
            return
        with self._lock:
            self._job = job
            start = not self._building
            self._building = True
        if start:
            self.run_worker(self._build_loop, thread=True, exit_on_error=False, group="plot-rows")

    def _build(self, plt, job) -> tuple:
        """A job's rows, strips and ``capture``, where the build runs."""
        seq, snapshot, size, theme = job
        rows = self._rows_for(plt, snapshot, size.width, size.height, theme)
        return seq, rows, [row_to_strip(row, size.width) for row in rows], size, self.capture(plt, snapshot, size, theme)

    def capture(self, plt, snapshot, size, theme):
        """What a plot keeps of a build just made with ``plt`` (in the build's
        thread: it reads nothing of the widget); given to ``captured``."""
        return None

    def captured(self, kept) -> None:
        """The newest build's ``capture``, on the loop."""

    def _build_loop(self) -> None:
        """In the worker thread: build the newest job until there is none."""
        from textual_plotext.plot import Plot

        if self._worker_plt is None:
            self._worker_plt = Plot()
        while True:
            with self._lock:
                job, self._job = self._job, None
                if job is None:
                    self._building = False
                    return
            try:
                self.app.call_from_thread(self._apply, *self._build(self._worker_plt, job))
            except RuntimeError:  # the app has stopped
                with self._lock:
                    self._building = False
                return

    def _apply(self, seq: int, rows: list[str], strips: list[Strip], size, kept=None) -> None:
        if seq < self._applied or not self.is_mounted:
            return
        self._applied = seq
        try:
            self.captured(kept)
            self._apply_rows(rows, strips, size)
        finally:
            if self.on_rows is not None:
                self.on_rows()

    def _apply_rows(self, rows: list[str], strips: list[Strip], size) -> None:
        if size != self.content_size:  # resized meanwhile: render_line rebuilds
            self._strips = None
            self.refresh()
            return
        old, old_strips = self._rows, self._strips
        self._rows, self._strips, self._rows_size = rows, strips, size
        if old is None or old_strips is None or len(old) != len(rows):
            self.refresh()
            return
        changed = []
        for y, (a, b) in enumerate(zip(old, rows)):
            if a == b:
                strips[y] = old_strips[y]  # keep the cached render of unchanged rows
                continue
            span = changed_span(row_cells(a), row_cells(b), size.width)
            if span is not None and span[1] > span[0]:
                changed.append(Region(span[0], y, span[1] - span[0], 1))  # only the cells that changed
        if changed:
            self.refresh(*changed)

    def render_line(self, y: int) -> Strip:
        size = self.content_size
        if self._strips is None or self._rows_size != size:
            # first draw or a resize: build here, on the loop, at the new size
            self._applied, self._rows, self._strips, self._rows_size, kept = self._build(
                self.plt, (self._seq, self.snapshot(), size, self._theme()))
            self.captured(kept)
        if 0 <= y < len(self._strips):
            return self._strips[y]
        return Strip.blank(size.width)
