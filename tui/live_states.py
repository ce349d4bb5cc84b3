"""What the live app's widgets and screens show of its run (``LiveRun``):
the task view's state, the status line's, the summary at the end and the
words under the face, each from the run and what the app knows (paused, the
camera's last reading) alone. The app decides when to show them."""

from __future__ import annotations

from rich.text import Text

from ..engine.run.session import Step
from ..engine.sensor import face_source as fs
from ..engine.sensor.status import FaceStatus
from .live_run import LiveRun, shown_path
from .screens.summary import summary_text
from .widgets.status_bar import StatusState
from .widgets.task_view import TaskState, step_event

#: How each face status is shown (its words are the status's own label).
_FACE_STYLE = {FaceStatus.NO_CAMERA: "red", FaceStatus.RECONNECTING: "red"}


def task_state(live: LiveRun, step: Step | None, paused: bool) -> TaskState:
    """The task view after ``step`` (``None``: before the first, or the last one again)."""
    env = live.session.env if live.session is not None else None
    c = live.task
    preferred, who = None, "you"
    if env is not None and env.episode >= 0:
        preferred = env.preferred_grip()
        who = "you" if live.user is None else "simulated user"
    event = "" if step is None else step_event(step.terminated, step.truncated, step.pressed)
    return TaskState(
        episode=(env.episode + 1) if env is not None and env.episode >= 0 else 0,
        episodes=live.config.episodes,
        step=env.steps if env is not None else 0,
        presses=env.presses if env is not None else 0,
        grips=c.grips, track_length=c.track_length,
        grip=env.grip if env is not None else 0,
        position=env.position if env is not None else 0,
        object=env.object if env is not None else 0,
        infinite=c.infinite,
        locked=bool(env.locked) if env is not None else False,
        last_action=step.action_name if step is not None else None,
        preferred=preferred, preferred_for=who, event=event,
        pending=live.pending_press, paused=paused and live.session is not None,
    )


def status_state(live: LiveRun, paused: bool) -> StatusState:
    return StatusState(running=not paused, agent=live.agent_label, user=live.user_label(short=True),
                       record=live.record_label(), saved=live.saved_path is not None and not live.unsaved)


def live_summary(live: LiveRun) -> str:
    """The summary screen's text at the session's end (a study's names its
    condition, never the agent)."""
    parts = live.parts
    if parts.condition is not None:
        agent, blind = f"condition {parts.condition} (hidden until the study is unblinded)", False
    else:
        agent, blind = parts.agent_name, parts.blind
    return summary_text(agent, blind, live.session.history, live.task.perfect_steps,
                        shown_path(live.record_path), shown_path(live.saved_path))


def face_status(live: LiveRun, reading: fs.FaceReading | None, timing: bool) -> Text:
    """The words under the face: the camera's state after ``reading`` (its
    speed and lag too if ``timing``), or that the face is simulated."""
    if live.face_source is None:
        if live.fallback:
            return Text.assemble(("no camera\n", "bold red"), ("simulated face", "dim"))
        return Text("simulated face", style="dim")
    r = reading
    if r is None:
        return Text("opening the camera…", style="yellow")
    if r.status == FaceStatus.TRACKING:
        if not timing:
            return Text("tracking", style="green")
        return Text(f"tracking {r.fps:.0f} fps\n{r.latency_ms:.0f} ms behind", style="green")
    status = FaceStatus(r.status)
    text, style = status.label, _FACE_STYLE.get(status, "yellow")
    if r.detail.startswith("camera stopped"):
        text, style = r.detail, "red"
    return Text(text, style=style)
