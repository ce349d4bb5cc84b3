"""The questions after a study session, one at a time, before the end
screen: a scale (← → to choose, or a digit for a short one), a choice, or
free text. enter goes on, ↑ back; escape leaves a question unanswered (a
participant may always decline to answer). Dismisses with the answers, item
id → value (``None`` where unanswered)."""

from __future__ import annotations

from rich.markup import escape
from textual import events
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Input, Static

from ...engine.study.questionnaire import Item, Questionnaire


def scale_line(item: Item, value: int | None, width: int = 41) -> str:
    """A scale as a ruler with the chosen point marked, its ends' words at its ends."""
    points = (item.high - item.low) // item.step + 1
    if points <= 11:
        cells = [f"[reverse] {v} [/reverse]" if v == value else f" {v} "
                 for v in range(item.low, item.high + 1, item.step)]
        ruler = "".join(cells)
    else:
        marks = ["·"] * points
        if value is not None:
            marks[(value - item.low) // item.step] = "[b reverse]●[/]"
        ruler = "├" + "".join(marks) + "┤"
    low, high = (escape(a) for a in item.anchors)
    chosen = "not chosen yet: ← →" + (" or a digit" if points <= 10 else "") if value is None else f"{value}"
    return f"{low}  {ruler}  {high}\n\nyour answer: [b]{chosen}[/b]"


def choice_line(item: Item, value: str | None) -> str:
    return "   ".join(f"[reverse] {n} {escape(o)} [/reverse]" if o == value else f" {n} {escape(o)} "
                      for n, o in enumerate(item.options, start=1))


class QuestionnaireScreen(ModalScreen[dict]):
    BINDINGS = [
        Binding("left", "move(-1)", "less", show=False),
        Binding("right", "move(1)", "more", show=False),
        Binding("enter", "next", "next"),
        Binding("up", "back", "back"),
        Binding("escape", "skip", "leave unanswered"),
    ]

    def __init__(self, questionnaire: Questionnaire, session: str) -> None:
        super().__init__()
        self.questionnaire, self.session = questionnaire, session
        self.answers: dict = {i.id: None for i in questionnaire.items}
        self.index = 0
        self.notice = ""

    @property
    def item(self) -> Item:
        return self.questionnaire.items[self.index]

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="questionnaire-box", classes="dialog"):
            yield Static(id="questionnaire-text")
            yield Input(id="questionnaire-input", max_length=2000, placeholder="type here (or nothing), then enter")
            yield Static(id="questionnaire-keys")

    def on_mount(self) -> None:
        self.show()

    def show(self) -> None:
        item, n = self.item, len(self.questionnaire.items)
        value = self.answers[item.id]
        head = f"[b]Questions about the session you just did[/b] ({escape(self.session)})\nquestion {self.index + 1} of {n}"
        if item.kind == "scale":
            body = scale_line(item, value)
        elif item.kind == "choice":
            body = choice_line(item, value) + "\n\n← → or a digit to choose"
        else:
            body = ""
        self.query_one("#questionnaire-text", Static).update(
            f"{head}\n\n[b]{escape(item.prompt)}[/b]\n\n{body}"
            + (f"\n\n[yellow]{escape(self.notice)}[/yellow]" if self.notice else ""))
        field = self.query_one("#questionnaire-input", Input)
        field.display = item.kind == "text"
        if item.kind == "text":
            field.value = value or ""
            field.focus()
        else:
            self.set_focus(None)
        last = self.index == n - 1
        self.query_one("#questionnaire-keys", Static).update(
            f"[b]enter[/b] {'done' if last else 'next'}   [b]↑[/b] back   [b]escape[/b] leave it unanswered")

    def _go(self, step: int) -> None:
        self.notice = ""
        self.index += step
        if self.index >= len(self.questionnaire.items):
            self.dismiss(dict(self.answers))
            return
        self.index = max(0, self.index)
        self.show()

    def action_move(self, direction: int) -> None:
        item, value = self.item, self.answers[self.item.id]
        if item.kind == "scale":
            if value is None:
                middle = item.low + (item.high - item.low) // item.step // 2 * item.step
                value = middle
            else:
                value = min(item.high, max(item.low, value + direction * item.step))
            self.answers[item.id] = value
        elif item.kind == "choice":
            at = item.options.index(value) if value in item.options else (-1 if direction > 0 else 0)
            self.answers[item.id] = item.options[(at + direction) % len(item.options)]
        self.notice = ""
        self.show()

    def on_key(self, event: events.Key) -> None:
        item = self.item
        if item.kind == "text" or event.character is None or not event.character.isdigit():
            return
        digit = int(event.character)
        if item.kind == "scale" and item.step == 1 and item.low <= digit <= item.high:
            self.answers[item.id] = digit
        elif item.kind == "choice" and 1 <= digit <= len(item.options):
            self.answers[item.id] = item.options[digit - 1]
        else:
            return
        event.stop()
        self.notice = ""
        self.show()

    def action_next(self) -> None:
        if self.item.kind == "text":
            self.answers[self.item.id] = self.query_one("#questionnaire-input", Input).value.strip() or None
        elif self.answers[self.item.id] is None:
            self.notice = "choose an answer first, or escape to leave it unanswered"
            self.show()
            return
        self._go(1)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.action_next()

    def action_back(self) -> None:
        if self.item.kind == "text":
            self.answers[self.item.id] = self.query_one("#questionnaire-input", Input).value.strip() or None
        self._go(-1)

    def action_skip(self) -> None:
        self.answers[self.item.id] = None
        self._go(1)
