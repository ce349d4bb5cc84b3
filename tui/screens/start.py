"""The first screen: what is about to happen and the one key that matters."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Static

_LEARNS = {
    True: "it must turn back, and it learns to read that on your face.",
    False: "it must turn back. This agent learns from your presses alone.",
    None: "it must turn back, and it learns what you want.",
}


class StartScreen(ModalScreen[bool]):
    """Dismisses with True to start, False to quit."""

    BINDINGS = [
        Binding("enter,space", "start", "Start"),
        Binding("q,escape", "leave", "Quit"),
        Binding("question_mark", "app.help", "Help"),
    ]

    def __init__(self, agent: str, task: str, user: str, episodes: int, step_limit: int = 500,
                 sees_face: bool | None = True) -> None:
        """``sees_face``: whether the agent reads the face (``None``: not said, a blind session)."""
        super().__init__()
        self.step_limit, self.sees_face = step_limit, sees_face
        self.agent_label, self.task_label, self.user_label, self.episodes = agent, task, user, episodes

    def _text(self) -> str:
        return (
            "[b]facevalue[/b]: an agent learns what you want from your face\n\n"
                f"agent  {self.agent_label}\n"
                f"task   {self.task_label}, {self.episodes} episode{'s' if self.episodes != 1 else ''}\n"
                f"user   {self.user_label}\n\n"
            "The agent carries a grip from the station ⌂ to the object ◆.\n"
            "When it does something you do not want, press [b]space[/b]:\n"
            f"{_LEARNS[self.sees_face]}\n"
            f"[dim]Early episodes can take hundreds of steps (the task stops one at {self.step_limit}).[/dim]\n\n"
            "[b]enter[/b] start   [b]?[/b] help   [b]q[/b] quit"
        )

    def compose(self) -> ComposeResult:
        with Vertical(id="start-box", classes="dialog"):
            yield Static(self._text(), id="start-text")

    def set_user(self, user: str) -> None:
        self.user_label = user
        if self.is_mounted:
            self.query_one("#start-text", Static).update(self._text())

    def action_start(self) -> None:
        self.dismiss(True)

    def action_leave(self) -> None:
        self.dismiss(False)
