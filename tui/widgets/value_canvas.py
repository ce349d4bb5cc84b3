"""A step drawn into the value plot's last plotext build, as plotext would
draw it.

Between two full builds (a page turn, a wider y range, a resize) the axes
stay put and a step only adds one segment to
each line and maybe a press. plotext redraws the whole plot for that
(6-12 ms, and the step's frame waited for it in a thread); here the
segment's cells are worked out with plotext's own coordinate and line
functions and only the rows they touch are re-rendered (well under a
millisecond, on the event loop). The rules it follows, from plotext 5.3.2's
``build_plot``: a braille line's cell shows the dots of all that line's
points in it; a later signal overwrites an earlier one's cell whole; cells
outside the canvas are dropped. tests/tui/test_widgets.py checks the rows
against plotext's own full build.
"""

from __future__ import annotations

import plotext._utility as ut

#: braille dot bits of plotext's code tuple (rows top to bottom, two columns)
_BITS = tuple(1 << i for i in range(8))


class ValueCanvas:
    """The matrix of one full build (``plt`` just built ``snapshot``:
    ``ValuePlot.snapshot()``'s value) and, for each signal, the cells its
    points lit. ``key`` says which axes it was built for."""

    def __init__(self, plt, snapshot, key) -> None:
        steps, values, td_errors, presses, _, _ = snapshot
        m = plt.monitor
        mx = m.matrix
        self.key = key
        self.marker = [row[:] for row in mx.marker]
        self.fullground = [row[:] for row in mx.fullground]
        self.style = [row[:] for row in mx.style]
        self.background = mx.background  # data never sets it
        self.col0, self.width = mx.Cols_canvas.start, len(mx.Cols_canvas)
        self.row0, self.height = mx.Rows_canvas.start, len(mx.Rows_canvas)
        self.xlim, self.ylim = m.xlim[0], m.ylim[0]
        n = m.signals
        # value, TD error, presses: plotext's colour and style of each (the
        # presses' as plotext chooses them, when there are none yet: a signal
        # that comes last changes nothing else)
        self.looks = [(m.color[s][0], m.style[s][0]) for s in range(min(n, 2))]
        self.press_look = ((m.color[2][0], m.style[2][0]) if n > 2
                           else (m.check_color("red"), m.check_style(None)))
        self.lines: list[dict] = [{}, {}]  # cell -> dot bits, per line
        self.pressed: set = set()
        self.last: tuple | None = None
        for i, step in enumerate(steps):
            self._add(step, values[i], td_errors[i])
        self.pressed = {self._cell(step, value) for step, value in presses}
        self.n = len(steps)

    def _dots(self, x0, x1, y0, y1) -> list[tuple[int, int]]:
        """The dots of a line segment, in 2x4 dots a cell (``get_lines``: the
        segment without its end, which the next one starts with)."""
        xs = ut.get_matrix_data([x0, x1], self.xlim, 2 * self.width)
        ys = ut.get_matrix_data([y0, y1], self.ylim, 4 * self.height)
        lx, ly = ut.get_line(xs, ys)
        return list(zip(lx[:-1], ly[:-1])) + [(xs[1], ys[1])]

    def _cell(self, step, value) -> tuple[int, int]:
        return (ut.get_matrix_data([step], self.xlim, self.width)[0],
                ut.get_matrix_data([value], self.ylim, self.height)[0])

    def _add(self, step, value, td_error) -> set:
        """Adds a step's points to the lines; returns the cells they lit."""
        last = self.last or (step, value, td_error)
        touched = set()
        for line, y0, y1 in ((self.lines[0], last[1], value), (self.lines[1], last[2], td_error)):
            for x, y in self._dots(last[0], step, y0, y1):
                cell = (x // 2, y // 4)
                line[cell] = line.get(cell, 0) | _BITS[(3 - y % 4) * 2 + x % 2]
                touched.add(cell)
        self.last = (step, value, td_error)
        return touched

    def add(self, step, value, td_error, pressed: bool) -> list[int]:
        """Draws one more step; returns the rows (top first) it changed."""
        touched = self._add(step, value, td_error)
        if pressed:
            cell = self._cell(step, value)
            self.pressed.add(cell)
            touched.add(cell)
        self.n += 1
        rows = set()
        for cx, cy in touched:
            if not (0 <= cx < self.width and 0 <= cy < self.height):
                continue  # plotext's remove_outsiders
            col, row = self.col0 + cx, self.row0 + cy
            if (cx, cy) in self.pressed:  # the last signal drawn wins the cell
                marker, (color, style) = "✖", self.press_look
            else:
                s = 1 if (cx, cy) in self.lines[1] else 0
                bits = self.lines[s][(cx, cy)]
                marker = ut.get_hd_marker(tuple(1 if bits & b else 0 for b in _BITS))
                color, style = self.looks[s]
            self.marker[row][col], self.fullground[row][col], self.style[row][col] = marker, color, style
            rows.add(len(self.marker) - 1 - row)
        return sorted(rows)

    def row(self, top: int) -> str:
        """Row ``top`` (0 the top one) as plotext's ``set_canvas`` writes it."""
        r = len(self.marker) - 1 - top
        marker, fg, st, bg = self.marker[r], self.fullground[r], self.style[r], self.background[r]
        cols = len(marker)
        out = []
        for col in range(cols):
            colors = [fg[col], st[col], bg[col]]
            if col == 0 or colors != [fg[col - 1], st[col - 1], bg[col - 1]]:
                out.append(ut.colors_to_ansi(*colors))
            out.append(marker[col])
            if col == cols - 1 or colors != [fg[col + 1], st[col + 1], bg[col + 1]]:
                out.append(ut.ansi_end)
        return "".join(out)
