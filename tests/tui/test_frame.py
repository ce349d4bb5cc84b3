"""What the step's frame is made of, kept as it was by the work on its time
(issue 29, item 4): the garbage collector waits while a step is drawn and
is on again after its frame, and the lines ChangedLines renders itself
are Textual's."""

from __future__ import annotations

import gc

import pytest
from textual.strip import Strip

from tests.tui.conftest import make_app

pytestmark = pytest.mark.usefixtures("in_tmp")


@pytest.fixture
def collector_on():
    was = gc.isenabled()
    gc.enable()
    yield
    if was:
        gc.enable()
    else:
        gc.disable()


async def test_the_collector_waits_through_a_step_and_is_on_again_after_its_frame(collector_on):
    app = make_app(show_start=False)
    seen = []
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        tick = app.live.tick
        app.live.tick = lambda *a: (seen.append(gc.isenabled()), tick(*a))[1]
        for _ in range(40):
            app.advance()
            assert not gc.isenabled()  # until the frame is on the screen
            await app.settle()
            await pilot.pause()
            assert gc.isenabled()
    assert seen == [False] * 40
    assert gc.isenabled()


async def test_a_collector_switched_off_elsewhere_stays_off(collector_on):
    app = make_app(show_start=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        gc.disable()
        for _ in range(5):
            app.advance()
            await app.settle()
            await pilot.pause()
            assert not gc.isenabled()


def _textual_lines(widget) -> list:
    """The widget's lines as Textual renders its whole text (``Widget._render_content``)."""
    from textual.visual import Visual, visualize

    width, height = widget.size
    strips = Visual.to_strips(widget, visualize(widget, widget.render()), width, height, widget.visual_style)
    blank = Strip.blank(width, widget.visual_style.rich_style)
    return [strips[y] if y < len(strips) else blank for y in range(height)]


def _segments(strip) -> list:
    return [(s.text, s.style, s.control) for s in strip]


@pytest.mark.parametrize("size", [(120, 40), (80, 24), (96, 30)], ids=["120x40", "80x24", "96x30"])
async def test_lines_rendered_one_at_a_time_are_textuals_whole_render(size):
    """ChangedLines renders a widget's changed lines itself: each is the
    line of Textual's render of the whole text, segment for segment (text,
    style, offsets), across steps, presses, pauses, episodes' ends, the
    body-language lines and the long lines cut off at 80 columns."""
    from facevalue.tui.widgets.channels_view import ChannelsView
    from facevalue.tui.widgets.face_view import FaceView
    from facevalue.tui.widgets.status_bar import StatusBar
    from facevalue.tui.widgets.task_view import TaskView

    app = make_app(show_start=False, modalities="face,head,gaze,motion")
    async with app.run_test(size=size) as pilot:
        await pilot.pause()
        widgets = [app.query_one(cls) for cls in (FaceView, TaskView, StatusBar, ChannelsView)]
        for i in range(120):
            if i % 9 == 4:
                app.action_feedback()
            if i % 31 == 30:
                app.action_pause()  # the paused line, then on again
                await pilot.pause()
                app.action_pause()
            app.advance()
            await pilot.pause()
            for widget in widgets:
                ours = [_segments(widget.render_line(y)) for y in range(widget.size.height)]
                assert ours == [_segments(s) for s in _textual_lines(widget)], (i, type(widget).__name__)


def test_a_changed_lines_span_from_its_characters_is_the_cells_span():
    """line_span skips the cell-by-cell comparison for lines that differ in
    their characters alone; what it marks is what that comparison marks."""
    import numpy as np
    from rich.text import Text

    from facevalue.tui.widgets.changed_lines import changed_span, line_key, line_span, text_cells

    rng = np.random.default_rng(3)
    alphabet = [" ", "a", "b", "⠁", "⣿", "✖", "界"]  # a two-cell character too

    def line(n):
        text = Text("".join(rng.choice(alphabet, n)), style=str(rng.choice(["", "dim"])))
        if n and rng.random() < 0.7:
            start = int(rng.integers(0, n))
            text.stylize(str(rng.choice(["green", "bold", "red on white"])), start, int(rng.integers(start, n + 1)))
        return text

    for trial in range(3000):
        a = line(int(rng.integers(0, 30)))
        b = a.copy() if rng.random() < 0.6 else line(int(rng.integers(0, 30)))
        if rng.random() < 0.8:  # the same styles, other characters
            chars = list(b.plain)
            for i in rng.integers(0, max(len(chars), 1), int(rng.integers(0, 4))):
                if chars:
                    chars[i] = str(rng.choice(alphabet))
            b = Text("".join(chars), style=b.style, spans=list(b.spans))
        width = int(rng.integers(1, 40))
        assert line_span(a, b, line_key(a), line_key(b), width) == changed_span(text_cells(a), text_cells(b), width), trial


async def test_selected_text_is_drawn_as_textual_draws_it():
    """With text selected in a widget, its lines are Textual's own render,
    the selection's highlight in them, the selection's end too."""
    from textual.geometry import Offset
    from textual.selection import Selection

    from facevalue.tui.widgets.task_view import TaskView

    app = make_app(show_start=False)
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        task = app.query_one(TaskView)
        for _ in range(3):
            app.advance()
            await pilot.pause()
        plain = [_segments(task.render_line(y)) for y in range(task.size.height)]
        app.screen.selections = {task: Selection(Offset(2, 0), Offset(10, 1))}
        await pilot.pause()
        selected = [_segments(task.render_line(y)) for y in range(task.size.height)]
        assert selected == [_segments(s) for s in _textual_lines(task)] and selected != plain
        app.advance()  # a step under the selection
        await pilot.pause()
        assert [_segments(task.render_line(y)) for y in range(task.size.height)] == \
            [_segments(s) for s in _textual_lines(task)]
        app.screen.selections = {}
        await pilot.pause()
        assert [_segments(task.render_line(y)) for y in range(task.size.height)] == \
            [_segments(s) for s in _textual_lines(task)]


async def test_the_episode_plot_is_rebuilt_in_the_step_that_ends_an_episode():
    """The live app builds the episode plot on the loop, in the step's own
    frame: when the step returns its rows are plotext's full build of the
    episodes so far, and no build waits in a thread."""
    from textual_plotext.plot import Plot

    from facevalue.tui.widgets.episode_plot import EpisodePlot

    app = make_app(show_start=False, episodes=100_000)
    fresh = Plot()
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        plot = app.query_one(EpisodePlot)
        ends = 0
        for _ in range(300):
            episodes = len(plot.steps)
            app.advance()
            if len(plot.steps) > episodes:
                ends += 1
                assert not plot.building
                size = plot.content_size
                assert plot._rows == plot._rows_for(fresh, plot.snapshot(), size.width, size.height, plot._theme())
            await pilot.pause()
        assert ends >= 3
