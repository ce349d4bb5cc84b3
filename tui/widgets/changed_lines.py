"""Send only the lines that changed: what keeps an SSH link quiet.

A widget using ``ChangedLines`` builds its whole content as one ``Text``
(``build_text(width)``) when its state changes, compares it line by line
with what is on screen, and marks only the changed lines dirty; Textual then
repaints (and writes to the terminal) those lines alone. ``render`` returns
the built text, rebuilding it when the size changed.
"""

from __future__ import annotations

from rich.text import Text
from textual.geometry import Region, Size


class ChangedLines:
    _built: Text | None = None
    _built_lines: list[Text] | None = None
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
        old, same_size = self._built_lines, self._built_size == size
        self._built, self._built_lines, self._built_size = text, lines, size
        if old is None or not same_size or len(old) != len(lines):
            self.refresh()
            return
        width = size.width
        changed = [Region(0, y, width, 1) for y, (a, b) in enumerate(zip(old, lines)) if a != b]
        if changed:
            self.refresh(*changed)

    def render(self) -> Text:
        size = self.content_size
        if self._built is None or self._built_size != size:
            self._built = self.build_text(size)
            self._built_lines = self._built.split("\n", allow_blank=True)
            self._built_size = size
        return self._built
