"""The widgets' pieces that can be checked without an app."""

from __future__ import annotations

import numpy as np
from rich.color import Color

from facevalue.tui.widgets import face_view
from facevalue.tui.widgets.face_view import braille
from facevalue.tui.widgets.plot_lines import PLOTEXT_HD_GROUP, hd_group, row_to_strip
from facevalue.tui.widgets.value_plot import _ticks, _yticks


def test_plotext_rows_become_strips_with_their_colours():
    row = "\x1b[48;5;0m\x1b[38;5;3m3.00┤\x1b[0m\x1b[48;2;1;2;3m  \x1b[0m\x1b[38;2;200;100;50;1m⣀✖\x1b[0m"
    strip = row_to_strip(row, 12)
    assert strip.text == "3.00┤  ⣀✖" + " " * 3 and strip.cell_length == 12
    first, gap, line = list(strip)[:3]
    assert first.style.color == Color.from_ansi(3) and first.style.bgcolor == Color.from_ansi(0)
    assert gap.style.bgcolor == Color.from_rgb(1, 2, 3) and gap.style.color is None
    assert line.style.color == Color.from_rgb(200, 100, 50) and line.style.bold


def test_a_row_wider_than_the_widget_is_cut():
    assert row_to_strip("\x1b[38;5;1m" + "x" * 30 + "\x1b[0m", 10).text == "x" * 10


def test_braille_draws_every_point_inside_the_box():
    rng = np.random.default_rng(0)
    points = rng.uniform(0, 100, (68, 2))
    lines = braille(points, 20, 6)
    assert len(lines) == 6 and all(len(line) == 20 for line in lines)
    dots = sum(bin(ord(c) - 0x2800).count("1") for line in lines for c in line if c != " ")
    assert dots >= 30  # 68 points and the lines between them, some sharing a dot


def test_a_face_keeps_its_aspect():
    tall = np.array([[0.0, 0.0], [1.0, 4.0]] * 34)
    lines = braille(tall, 20, 4)
    used = {i for line in lines for i, c in enumerate(line) if c != " "}
    assert max(used) - min(used) < 5  # a tall thin face is not stretched across the width


def test_ticks_are_round_and_inside_the_range():
    assert _ticks(1, 120, 5) == [25, 50, 75, 100]
    assert _ticks(181, 300, 5) == [200, 225, 250, 275, 300]
    assert _ticks(1, 3, 5) == [1, 2, 3]


def test_value_ticks_are_round():
    assert _yticks(-1.0, 0.5) == [-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5]
    assert _yticks(-5.5, 1.5) == [-5.0, -4.0, -3.0, -2.0, -1.0, 0.0, 1.0]


def test_the_faster_braille_grouping_is_plotexts_own_result():
    import plotext._utility

    assert plotext._utility.hd_group is hd_group  # installed for the pinned plotext
    rng = np.random.default_rng(0)
    for trial in range(200):
        n = int(rng.integers(1, 900))
        x = rng.uniform(0, 200, n)
        if trial % 3 == 0:
            x = np.round(x)  # many points in one cell
        y = rng.uniform(0, 80, n)
        x[rng.random(n) < 0.02] = np.nan  # gaps in a line
        x, y = x.tolist(), y.tolist()
        factors = (2, 4) if trial % 2 else (2, 3)
        xf, yf = [factors[0]] * n, [factors[1]] * n
        assert hd_group(x, y, xf, yf) == PLOTEXT_HD_GROUP(x, y, xf, yf), trial


async def test_a_step_drawn_into_the_value_plot_is_plotexts_full_rebuild():
    """ValueCanvas draws most steps into the last build; at every step the
    rows are the ones plotext builds from scratch, across page turns, a y
    range that widens, presses (the first of a page too) and a gap."""
    from textual.app import App
    from textual_plotext.plot import Plot

    from facevalue.tui.widgets.value_plot import ValuePlot

    class PlotApp(App):
        threaded_plots = False  # full builds on the loop: each add is done when it returns

        def compose(self):
            yield ValuePlot()

    rng = np.random.default_rng(1)
    fresh = Plot()
    for size in ((70, 21), (47, 12)):
        app = PlotApp()
        async with app.run_test(size=size) as pilot:
            await pilot.pause()
            plot = app.query_one(ValuePlot)
            rebuilt = []
            replot = plot._replot
            plot._replot = lambda: (rebuilt.append(len(plot.steps)), replot())
            value = 0.0
            for step in range(1, 231):
                value += rng.normal(0, 0.15)
                td = float(rng.normal(0, 0.4)) * (4 if step in (40, 200) else 1)
                if step == 226:
                    td = float("nan")
                plot.add(step, value, td, bool(rng.random() < 0.08))
                full = plot._rows_for(fresh, plot.snapshot(), plot.content_size.width, plot.content_size.height,
                                      plot._theme())
                assert plot._rows == full, (size, step)
                assert [s.text for s in plot._strips] == [row_to_strip(r, plot.content_size.width).text for r in full]
            assert len(rebuilt) < 30, rebuilt  # most steps were drawn in, not rebuilt


def _braille_drawn_dot_by_dot(points: np.ndarray, width: int, height: int) -> list[str]:
    """face_view.braille as it was before it was vectorised (a loop a segment and a dot)."""
    dots_w, dots_h = 2 * width, 4 * height
    grid = np.zeros((dots_h, dots_w), dtype=bool)
    pts = np.asarray(points, dtype=float)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    scale = min((dots_w - 1) / span[0], (dots_h - 1) / span[1])
    offset = (np.array([dots_w - 1, dots_h - 1]) - span * scale) / 2
    xy = (pts - lo) * scale + offset
    segments = []
    for start, end, closed in face_view._RUNS:
        run = xy[start:end]
        segments.append(run)
        pairs = list(zip(run[:-1], run[1:])) + ([(run[-1], run[0])] if closed else [])
        for a, b in pairs:
            n = int(max(abs(b - a))) + 1
            t = np.linspace(0.0, 1.0, n + 1)[:, None]
            segments.append(a + t * (b - a))
    every = np.rint(np.concatenate(segments)).astype(int)
    every[:, 0] = every[:, 0].clip(0, dots_w - 1)
    every[:, 1] = every[:, 1].clip(0, dots_h - 1)
    grid[every[:, 1], every[:, 0]] = True
    lines = []
    for row in range(height):
        chars = []
        for col in range(width):
            code = 0x2800
            cell = grid[4 * row: 4 * row + 4, 2 * col: 2 * col + 2]
            for r in range(4):
                for c in range(2):
                    if cell[r, c]:
                        code |= face_view._BITS[r][c]
            chars.append(chr(code) if code != 0x2800 else " ")
        lines.append("".join(chars))
    return lines


def test_the_vectorised_braille_face_is_the_loops_result():
    from tests.tui.conftest import still_face

    rng = np.random.default_rng(2)
    faces = [still_face(0)] + [still_face(0) + rng.normal(0, 3, (68, 2)) for _ in range(100)]
    faces += [rng.uniform(0, 500, (68, 2)) for _ in range(50)]
    for i, face in enumerate(faces):
        width, height = int(rng.integers(2, 40)), int(rng.integers(1, 20))
        assert braille(face, width, height) == _braille_drawn_dot_by_dot(face, width, height), i


def test_a_turned_page_keeps_its_steps_inside_its_y_range():
    """A new page's y range holds the steps it keeps (it was reset to -1..0.5,
    and a kept value of 1.7 ran off the plot), and no more than that."""
    from facevalue.tui.widgets.value_plot import ValuePlot

    plot = ValuePlot()
    for step in range(1, ValuePlot.WINDOW + 1):
        plot.add(step, 1.7 if step == ValuePlot.WINDOW - 5 else 0.1, -3.2 if step == 10 else 0.0, False)
    assert plot.y_range == (-4, 2.0)
    plot.add(ValuePlot.WINDOW + 1, 0.2, 0.1, False)
    assert plot.page == (ValuePlot.WINDOW + 1 - ValuePlot.KEEP, 2 * ValuePlot.WINDOW - ValuePlot.KEEP)
    assert plot.y_range == (-1.0, 2.0)  # 1.7 is kept, -3.2 is not
