"""Quit while the agent is unsaved? Save and quit, quit, or stay."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Static


class QuitScreen(ModalScreen[str]):
    """Dismisses with "save" (save, then quit), "quit" or "stay"."""

    BINDINGS = [
        Binding("s", "choose('save')", "Save and quit"),
        Binding("y,q", "choose('quit')", "Quit without saving"),
        Binding("n,escape", "choose('stay')", "Stay"),
    ]

    def __init__(self, record: str | None) -> None:
        super().__init__()
        self.record = record

    def compose(self) -> ComposeResult:
        where = f"The session record is kept in {self.record}.\n" if self.record else ""
        with Vertical(id="quit-box", classes="dialog"):
            yield Static(
                "[b]Quit?[/b] The agent has learned since it was last saved.\n"
                f"{where}\n"
                "  [b]s[/b]  save the agent, then quit\n"
                "  [b]y[/b]  quit without saving it\n"
                "  [b]n[/b]  stay (esc)"
            )

    def action_choose(self, choice: str) -> None:
        self.dismiss(choice)
