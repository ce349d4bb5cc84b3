"""The grip-selection task as a person sees it: the station and its grips,
the ten-step track, the object, the agent, and what just happened."""

from __future__ import annotations

from dataclasses import dataclass

from rich.text import Text
from textual.geometry import Size
from textual.widget import Widget

from .changed_lines import ChangedLines


@dataclass(frozen=True)
class TaskState:
    """Everything the view draws, in one value (so a redraw is a comparison away)."""

    episode: int  # 1-based; 0 before the first step
    episodes: int
    step: int
    presses: int
    grips: int
    track_length: int
    grip: int
    position: int
    object: int
    infinite: bool
    locked: bool
    last_action: str | None = None
    #: The grip the user wants for this object, and who is told.
    preferred: int | None = None
    preferred_for: str = "you"
    #: What this step was: "feedback" (a −1), "grasp" (success), "cut" (the
    #: episode reached the task's step limit) or "".
    event: str = ""
    #: A press made since the last step (applied at the next).
    pending: bool = False
    paused: bool = False


def step_event(terminated: bool, truncated: bool, pressed: bool) -> str:
    """A step's ``TaskState.event``: a grasp, a cut, or a press (in that order)."""
    return "grasp" if terminated else "cut" if truncated else "feedback" if pressed else ""


class TaskView(ChangedLines, Widget):
    """Draws a ``TaskState`` in seven lines; ``show`` replaces it and repaints
    the lines that changed."""

    DEFAULT_CSS = """
    TaskView { height: 7; text-wrap: nowrap; text-overflow: ellipsis; }
    """

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002 - Textual's name
        super().__init__(id=id)
        self.state: TaskState | None = None

    def show(self, state: TaskState) -> None:
        if state == self.state:
            return
        self.state = state
        self.update_lines()

    def build_text(self, size: Size) -> Text:
        s = self.state
        if s is None:
            return Text("waiting for the session to start", style="dim")
        width = max(size.width, 30)
        out = Text(no_wrap=True, overflow="ellipsis")
        # counters
        episode = f"Episode {s.episode}/{s.episodes}" if s.episode else "Not started"
        out.append(episode, style="bold")
        out.append(f"   step {s.step}   presses {s.presses}")
        if s.paused:
            out.append("   ❚❚ paused", style="bold yellow")
        out.append("\n")
        # the station's grips
        roomy = width >= 22 + 4 * s.grips
        out.append("grips at the station  " if roomy else "grips ")
        for g in range(s.grips):
            label = f" {g + 1} "
            if g == s.grip:
                out.append(label, style="bold reverse")
            else:
                out.append(label, style="dim")
            if roomy:
                out.append(" ")
        out.append("\n")
        # the track: station, track_length steps, the object at the end
        slots = s.track_length + 1
        cell = max(3, min(7, (width - 2) // slots))
        track = Text()
        for p in range(slots):
            if p == s.position:
                glyph = "✔" if s.event == "grasp" else ("◀" if s.locked or s.last_action == "down" else "▶")
                style = "bold white on red" if s.locked else ("bold black on green" if s.event == "grasp" else "bold black on cyan")
                track.append(f"{glyph}{s.grip + 1}".center(cell), style=style)
            elif p == 0:
                track.append("⌂".center(cell), style="bold")
            elif p == s.track_length:
                track.append("◆".center(cell), style="bold magenta")
            else:
                track.append("·".center(cell), style="dim")
        out.append_text(track)
        out.append("\n")
        label_obj = f"object {s.object + 1}" + (" (new)" if s.infinite else "")
        gap = max(1, cell * slots - len("station") - len(label_obj))
        out.append("station" + " " * gap, style="dim")
        out.append(label_obj + "\n", style="magenta")
        # what just happened
        if s.event == "feedback":
            # the flash: one step long, one line wide (a box border that
            # changed colour would repaint the whole box over the wire)
            out.append(" ✖ feedback −1 ", style="bold white on red")
            if s.locked:
                out.append(" only 'down' until the station", style="red")
        elif s.event == "grasp":
            out.append(f" ✔ grasped with grip {s.grip + 1} in {s.step} steps ", style="bold black on green")
        elif s.event == "cut":
            out.append(f"◼ episode cut off after {s.step} steps (the task's limit)", style="bold yellow")
        elif s.locked:
            out.append("◀ returning to the station after feedback", style="red")
        elif s.last_action:
            out.append(f"last action: {s.last_action}", style="dim")
        out.append("\n")
        if s.pending:
            out.append("• feedback noted: it counts at the next step", style="bold yellow")
        out.append("\n")
        if s.preferred is not None:
            if s.preferred_for == "you":
                out.append("You want ", style="italic")
                out.append(f"grip {s.preferred + 1}", style="bold italic")
                out.append(" for this object (the agent cannot see this)", style="italic")
            else:
                out.append(f"The {s.preferred_for} wants grip {s.preferred + 1} for this object", style="italic dim")
        return out
