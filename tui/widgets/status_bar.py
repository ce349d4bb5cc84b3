"""One line under the plots: running or paused, the agent, who the user is,
and where the session is recorded. It changes only when one of those does."""

from __future__ import annotations

from dataclasses import dataclass

from rich.text import Text
from textual.geometry import Size
from textual.widget import Widget

from .changed_lines import ChangedLines


@dataclass(frozen=True)
class StatusState:
    running: bool
    agent: str
    user: str
    record: str
    saved: bool = False


class StatusBar(ChangedLines, Widget):
    DEFAULT_CSS = """
    StatusBar { height: 1; text-wrap: nowrap; text-overflow: ellipsis; }
    """

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.state: StatusState | None = None

    def show(self, state: StatusState) -> None:
        if state != self.state:
            self.state = state
            self.update_lines()

    def build_text(self, size: Size) -> Text:
        s = self.state
        if s is None:
            return Text("")
        out = Text(no_wrap=True, overflow="ellipsis")
        out.append(" ▶ running " if s.running else " ❚❚ paused ", style="bold black on green" if s.running else "bold black on yellow")
        out.append(f" agent {s.agent} ", style="bold")
        if s.saved:  # beside the agent: at 80 columns the line's end is cut off
            out.append("(saved) ", style="green")
        out.append("│ ", style="dim")
        out.append(s.user)
        out.append(" │ ", style="dim")
        out.append(s.record, style="dim")
        return out
