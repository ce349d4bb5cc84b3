"""The end of a session: totals, steps per episode, where the record is."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from ...engine.run.session import Episode


def summary_text(agent: str, blind: bool, episodes: list[Episode], perfect: int,
                 record: str | None, saved: str | None) -> str:
    steps = sum(e.steps for e in episodes)
    presses = sum(e.presses for e in episodes)
    lines = ["[b]Session finished[/b]", ""]
    lines.append(f"agent      {agent}" + ("  (it was hidden: a blind session)" if blind else ""))
    lines.append(f"episodes   {len(episodes)}")
    lines.append(f"steps      {steps}  (a perfect agent: {perfect * len(episodes)})")
    lines.append(f"presses    {presses}")
    turned = sum(e.turned_back_before_press for e in episodes)
    wrong = sum(e.wrong_trips for e in episodes)
    lines.append(f"wrong-grip {wrong} trips, {turned} turned back before a press")
    lines.append("")
    for start in range(0, len(episodes), 10):
        chunk = episodes[start:start + 10]
        lines.append("episode  " + "".join(f"{e.episode + 1:>5}" for e in chunk))
        lines.append("steps    " + "".join(f"{str(e.steps) + ('*' if e.truncated else ''):>5}" for e in chunk))
        lines.append("presses  " + "".join(f"{e.presses:>5}" for e in chunk))
    if any(e.truncated for e in episodes):
        lines.append("[dim]* cut off at the task's step limit[/dim]")
    lines.append("")
    lines.append(f"record     {record}" if record else "record     not kept (--no-record)")
    if saved:
        lines.append(f"agent file {saved}")
    lines.append("")
    lines.append("[b]s[/b] save the agent   [b]q[/b] quit")
    return "\n".join(lines)


class SummaryScreen(ModalScreen[None]):
    BINDINGS = [
        Binding("s", "app.save", "Save agent"),
        Binding("q", "app.quit_session", "Quit"),
    ]

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="summary-box", classes="dialog"):
            yield Static(self.text, id="summary-text")

    def update(self, text: str) -> None:
        self.text = text
        self.query_one("#summary-text", Static).update(text)
