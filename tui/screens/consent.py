"""A study session's first screen: the study's instructions and consent
notice (from its config). Nothing is recorded until the participant accepts."""

from __future__ import annotations

from rich.markup import escape
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static


def paragraphs(text: str) -> str:
    """``text`` with the line breaks inside its paragraphs removed (a TOML
    string's), so the dialog wraps it at its own width."""
    return "\n\n".join(" ".join(p.split()) for p in text.strip().split("\n\n"))


class ConsentScreen(ModalScreen[bool]):
    """Dismisses with True when the participant agrees, False when they do not."""

    BINDINGS = [
        Binding("enter", "agree", "I agree, start"),
        Binding("q,escape", "decline", "I do not agree"),
    ]

    def __init__(self, title: str, session: str, instructions: str, consent: str) -> None:
        super().__init__()
        self.title_text, self.session, self.instructions, self.consent = title, session, instructions, consent

    def compose(self) -> ComposeResult:
        # the config's words are shown as written, not read as markup
        with VerticalScroll(id="consent-box", classes="dialog"):
            yield Static(
                f"[b]{escape(self.title_text)}[/b]\n{escape(self.session)}\n\n"
                f"{escape(paragraphs(self.instructions))}\n\n[b]Consent[/b]\n{escape(paragraphs(self.consent))}\n\n"
                "[b]enter[/b] I agree, start   [b]q[/b] I do not agree (nothing is recorded)",
                id="consent-text")

    def action_agree(self) -> None:
        self.dismiss(True)

    def action_decline(self) -> None:
        self.dismiss(False)
