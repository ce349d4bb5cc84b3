"""Send only the lines that changed: what keeps an SSH link quiet.

A widget using ``ChangedLines`` builds its whole content as one ``Text``
(``build_text(width)``) when its state changes, compares it cell by cell
with what is on screen, and marks dirty only the span of each line that
changed; Textual then repaints (and writes to the terminal) those alone. ``render`` returns
the built text, rebuilding it when the size changed.
"""

from __future__ import annotations

from rich.cells import cell_len
from rich.text import Text
from textual.geometry import Region, Size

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


def span_regions(old_cells: list, new_cells: list, width: int) -> list[Region]:
    """The dirty regions, one per changed row, covering only the changed cells."""
    regions = []
    for y, (a, b) in enumerate(zip(old_cells, new_cells)):
        if a is b:
            continue
        span = changed_span(a, b, width)
        if span is not None and span[1] > span[0]:
            regions.append(Region(span[0], y, span[1] - span[0], 1))
    return regions


class ChangedLines:
    _built: Text | None = None
    _built_lines: list[Text] | None = None
    _built_cells: list | None = None
    _built_size: Size | None = None

    def build_text(self, size: Size) -> Text:  # pragma: no cover - each widget's own
        raise NotImplementedError

    def update_lines(self) -> None:
        """The state changed: rebuild, and refresh the lines that differ."""
        if not self.is_mounted or not self.size:
            self._built = None
            self.refresh()
            return
        size = self.content_size
        text = self.build_text(size)
        lines = text.split("\n", allow_blank=True)
        old, old_cells, same_size = self._built_lines, self._built_cells, self._built_size == size
        cells = [text_cells(line) for line in lines]
        self._built, self._built_lines, self._built_cells, self._built_size = text, lines, cells, size
        if old is None or old_cells is None or not same_size or len(old) != len(lines):
            self.refresh()
            return
        changed = span_regions(old_cells, cells, size.width)
        if changed:
            self.refresh(*changed)

    def render(self) -> Text:
        size = self.content_size
        if self._built is None or self._built_size != size:
            self._built = self.build_text(size)
            self._built_lines = self._built.split("\n", allow_blank=True)
            self._built_cells = [text_cells(line) for line in self._built_lines]
            self._built_size = size
        return self._built
