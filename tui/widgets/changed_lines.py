"""Send only the lines that changed: what keeps an SSH link quiet.

A widget using ``ChangedLines`` builds its whole content as one ``Text``
(``build_text(width)``) when its state changes, compares it cell by cell
with what is on screen, and marks dirty only the span of each line that
changed; Textual then repaints (and writes to the terminal) those alone. ``render`` returns
the built text, rebuilding it when the size changed; ``render_line`` hands
Textual each line's strip, rendered here, a changed line alone.
"""

from __future__ import annotations

from rich.cells import cell_len
from rich.segment import Segment
from rich.text import Text
from textual.content import Content, _FormattedLine
from textual.geometry import Region, Size
from textual.strip import Strip

_BLANK = (" ", None)


def changed_span(old: list | None, new: list | None, width: int) -> tuple[int, int] | None:
    """The first and one-past-last cell where two rows of ``(char, style)``
    cells differ, padded with blanks to ``width``; ``None`` if they are the
    same. A row given as ``None`` (cells unknown) differs everywhere."""
    if old is None or new is None:
        return (0, width)
    n = max(len(old), len(new), width)
    a = old + [_BLANK] * (n - len(old))
    b = new + [_BLANK] * (n - len(new))
    first = next((i for i in range(n) if a[i] != b[i]), None)
    if first is None:
        return None
    last = next(i for i in range(n - 1, -1, -1) if a[i] != b[i])
    return (min(first, width), min(last + 1, width))


def text_cells(line: Text) -> list | None:
    """A line of text as ``(char, style)`` cells; ``None`` when a character is
    not one cell wide (then the whole line is repainted)."""
    plain = line.plain
    if cell_len(plain) != len(plain):
        return None
    styles = [[str(line.style)] for _ in plain]
    for span in line.spans:
        for i in range(span.start, min(span.end, len(plain))):
            styles[i].append(str(span.style))
    return [(ch, tuple(st)) for ch, st in zip(plain, styles)]


def line_span(old: Text, new: Text, old_key: tuple, new_key: tuple, width: int) -> tuple[int, int] | None:
    """``changed_span`` of two lines' ``text_cells``; when only the
    characters differ (the same styles over the same length, one cell a
    character: a face's braille rows), from the characters alone."""
    a, b = old_key[0], new_key[0]
    if old_key[1:] != new_key[1:] or len(a) != len(b) or cell_len(a) != len(a) or cell_len(b) != len(b):
        return changed_span(text_cells(old), text_cells(new), width)
    n = len(a)
    first = next((i for i in range(n) if a[i] != b[i]), None)
    if first is None:
        return None
    last = next(i for i in range(n - 1, -1, -1) if a[i] != b[i])
    return (min(first, width), min(last + 1, width))


def line_key(line: Text) -> tuple:
    """What a line's render depends on: its text and its styles."""
    return line.plain, str(line.style), tuple((span.start, span.end, str(span.style)) for span in line.spans)


class ChangedLines:
    """A widget mixin (before ``Widget``): ``build_text``, then ``update_lines``
    after each change.

    The strips are rendered here a line at a time, each as Textual renders
    it within the whole text (``Content``'s own per-line steps, with the
    line's offsets), and only the lines that changed: Textual renders the
    whole text at every refresh, most of a step's cost in the face and the
    task (tests/tui/test_frame.py checks the lines against Textual's whole
    render). While text is selected in the widget, Textual renders it."""

    _built: Text | None = None
    _built_lines: list[Text] | None = None
    _built_keys: list | None = None
    _built_size: Size | None = None
    _line_strips: list | None = None
    _strips_for = None  # what the strips were rendered for: the widget's style, the theme, the width
    _whole_stale = True  # Textual's own render (under a selection) is not of the built text
    _shapes: dict = {}  # (row, styles) -> the segments' (start, end, style) Textual gave such a line

    def build_text(self, size: Size) -> Text:  # pragma: no cover - each widget's own
        raise NotImplementedError

    def _keep(self, text: Text, size: Size) -> list[Text]:
        lines = text.split("\n", allow_blank=True)
        self._built, self._built_lines, self._built_size = text, lines, size
        self._built_keys = [line_key(line) for line in lines]
        self._whole_stale = True
        return lines

    def update_lines(self) -> None:
        """The state changed: rebuild, and refresh the lines that differ."""
        if not self.is_mounted or not self.size:
            self._built = None
            self.refresh()
            return
        size = self.content_size
        old, old_keys, old_strips, same_size = self._built_lines, self._built_keys, self._line_strips, self._built_size == size
        lines = self._keep(self.build_text(size), size)
        keys = self._built_keys
        strips = self._line_strips = [None] * len(lines)
        if old is None or old_keys is None or old_strips is None or not same_size or len(old) != len(lines):
            self.refresh()
            return
        changed = []
        for y, (a, b) in enumerate(zip(old_keys, keys)):
            if a == b:
                strips[y] = old_strips[y]  # the same line: its strip stays
                continue
            span = line_span(old[y], lines[y], a, b, size.width)
            if span is not None and span[1] > span[0]:
                changed.append(Region(span[0], y, span[1] - span[0], 1))
        if changed:
            self.refresh(*changed)

    def render(self) -> Text:
        size = self.content_size
        if self._built is None or self._built_size != size:
            self._keep(self.build_text(size), size)
            self._line_strips = None
        return self._built

    def render_line(self, y: int) -> Strip:
        if self.text_selection is not None:  # Textual draws the selection
            if self._whole_stale:
                self._whole_stale = False
                self._render_content()
            return super().render_line(y)
        self._dirty_regions.clear()  # Textual's own render, which clears them, is not used
        self.render()
        width = self.size.width
        key = (self.visual_style, self.app.theme, width)
        if self._strips_for != key:
            self._shapes = {}
            self._whole_stale = True
        if self._line_strips is None or self._strips_for != key or len(self._line_strips) != len(self._built_lines):
            self._line_strips, self._strips_for = [None] * len(self._built_lines), key
        if not 0 <= y < len(self._line_strips):
            return Strip.blank(width, self.visual_style.rich_style)
        strip = self._line_strips[y]
        if strip is None:
            strip = self._line_strips[y] = self._render_one(self._built_lines[y], y, width)
        return strip

    def _render_one(self, line: Text, y: int, width: int) -> Strip:
        """Line ``y`` as ``Visual.to_strips`` renders it in the whole text
        (``Content._wrap_and_format`` and ``render_strips``, a line at a time)."""
        get_rule = self.styles.get
        overflow = get_rule("text_overflow", "fold")
        if get_rule("text_wrap", "wrap") != "nowrap" or overflow == "fold" or not width:
            # one line may become several: Textual's render of the whole text
            if self._whole_stale:
                self._whole_stale = False
                self._render_content()
            return super().render_line(y)
        align = get_rule("text_align", "left")
        plain = line.plain
        shape = None
        if align in ("left", "start") and len(plain) <= width and plain.isprintable() and cell_len(plain) == len(plain):
            # Where Textual cuts such a line into segments and how it styles
            # each depends on its styles, length and row alone, not its
            # characters (the face's rows: one green run each, new characters every step).
            shape = (y, len(plain), *self._built_keys[y][1:])
            pieces = self._shapes.get(shape)
            if pieces is not None:
                return Strip([Segment(plain[start:end], style) for start, end, style in pieces], len(plain))
        content = Content.from_rich_text(line, console=self.app.console).expand_tabs(8)
        content = content.truncate(width, ellipsis=overflow == "ellipsis")
        formatted = _FormattedLine(self._get_style, content, width, y=y, align=align)
        strip = Strip(*formatted.to_strip(self.visual_style))
        if self.auto_links and not self.is_container and not self.screen._selecting:
            strip = strip._apply_link_style(self.link_style)
        if shape is not None and "".join(segment.text for segment in strip) == plain \
                and not any(segment.control for segment in strip):
            if len(self._shapes) > 256:
                self._shapes.clear()
            x, pieces = 0, []
            for segment in strip:
                pieces.append((x, x + len(segment.text), segment.style))
                x += len(segment.text)
            self._shapes[shape] = pieces
        return strip
