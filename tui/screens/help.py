"""What the keys do and what the screen shows."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from ..console import REPLAY_SPEEDS

HELP = """\
[b]facevalue: teach a machine with your face[/b]
[dim]↑↓ scroll · any other key: back[/dim]

The agent carries a grip from the station [b]⌂[/b] to the object [b]◆[/b],
ten steps away. At the station it must pick the grip [i]you[/i] want
for that object, which it cannot see. It learns from your
feedback, and from your face, which it watches all along.

[b]Keys[/b]
  [b]space[/b], [b]enter[/b]  "no, not that": −1 to the agent, which must go
                back to the station; counts at the next step
  [b]p[/b]             pause / resume
  [b]n[/b]             one step while paused
  [b]s[/b]             save the agent (and its critic, if it has one)
  [b]?[/b]             this help     [b]ctrl+p[/b]  all commands
  [b]q[/b]             quit (asks first if the agent is unsaved)

[b]On screen[/b]
  task   the agent ▶ with its grip number; red ◀ after feedback
  face   the 68 points the agent sees, and the camera's state
  value  what the agent expects (it learns to predict your
         presses), its TD error (surprise), ✖ where you pressed
  steps  steps per finished episode; a perfect agent takes 11\
"""

REPLAY_HELP = """\
[b]facevalue replay: a recorded session, shown again[/b]
[dim]↑↓ scroll · any other key: back[/dim]

The session as it was recorded, at its pace or faster: the task,
the agent's value and TD error, the steps per episode, and the
face the agent got (its 68 points, from the record). No camera
watches and no agent runs; a blind record keeps its agent hidden.

[b]Keys[/b]
  [b]p[/b], [b]space[/b]      pause / resume (at the end: again from the start)
  [b]n[/b]             one step while paused
  [b]←[/b] [b]→[/b]           the previous / next episode, at its first step
  [b]+[/b] [b]-[/b]           faster / slower (×{slowest:g} to ×{fastest:g})
  [b]?[/b]             this help
  [b]q[/b]             quit

[b]On screen[/b]
  task   the agent ▶ with its grip number; red ◀ after feedback;
         the grip the user wanted, where a grasp shows it
  face   the points the agent got at that step, or no face
  value  its value estimate, TD error, ✖ where the user pressed
  status the speed, the time into the record at its own pace
         (its step time a step) and its length\
""".format(slowest=REPLAY_SPEEDS[0], fastest=REPLAY_SPEEDS[-1])


SCROLL_KEYS = {"up": "scroll_up", "down": "scroll_down", "pageup": "scroll_page_up",
               "pagedown": "scroll_page_down", "home": "scroll_home", "end": "scroll_end"}


class HelpScreen(ModalScreen[None]):
    """``text``: the live app's help, or another app's (the replay's)."""

    BINDINGS = [Binding("escape,question_mark,q,enter,space", "dismiss_help", "Back", show=False)]

    def __init__(self, text: str = HELP) -> None:
        super().__init__()
        self.text = text

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="help-box", classes="dialog"):
            yield Static(self.text, id="help-text")

    def action_dismiss_help(self) -> None:
        # keys that came in together all reach this screen: the second would
        # pop the screen under it (Textual's ScreenStackError), once it is gone
        if self.is_active:
            self.dismiss(None)

    def on_key(self, event) -> None:
        event.stop()
        if event.key in SCROLL_KEYS:  # on a short terminal the text is longer than the box
            getattr(self.query_one("#help-box", VerticalScroll), SCROLL_KEYS[event.key])()
            return
        self.action_dismiss_help()
