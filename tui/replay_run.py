"""A replay: the session record behind ``facevalue replay``, outside the widgets.

It holds the record's steps and a cursor (how many of them are shown), knows
where each episode begins and after which step its episode line comes, and
says what the app shows of a step: the task as it was after the step, which
the record keeps, and what follows from it (the presses so far, the lock
after a press, the grip the user wanted, known from a grasp). No camera, no
agent, and no Textual here.

A blind record replays blind: the agent is named as the session named it on
screen (hidden, or a study's condition code), and the end line, where a
blind run names its agent, is read for whether the session was complete only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..engine.run.record import MAX_EPISODE, SessionRecord
from ..engine.world.task import STEP_SECONDS, TaskConfig
from .live_run import shown_path


#: The largest task the screen draws: a digit per grip (as facevalue run), a cell per step of the track.
DRAWN = {"grips": 9, "track_length": 100}


@dataclass(frozen=True)
class Run:
    """The steps of one episode in the record: ``steps[start:stop]``."""

    episode: int
    start: int
    stop: int


class Replay:
    """``record``: a session as ``engine.run.record.read_session`` read it.
    Raises ``ValueError`` (naming the file) for a record the replay cannot
    draw: no steps, or not the grip-selection task."""

    def __init__(self, record: SessionRecord) -> None:
        self.record = record
        self.path = Path(record.path)
        header = record.header
        task = header.get("task", {})
        if "grips" not in task:
            raise ValueError(f"{self.path}:1: the header's task has no 'grips': expected the grip-selection "
                             "task, the one facevalue replay draws (this is another, e.g. Clever Hans)")
        for name, most in DRAWN.items():
            if type(task.get(name)) is int and not 1 <= task[name] <= most:
                raise ValueError(f"{self.path}:1: the header's task.{name} is {task[name]}: expected 1 to {most}, "
                                 "what the replay's screen draws")
        try:
            self.task = TaskConfig(grips=task["grips"], objects=task.get("objects"),
                                   track_length=task.get("track_length", 10), max_steps=task.get("max_steps", 500))
        except ValueError as error:
            raise ValueError(f"{self.path}:1: the header's task cannot be drawn: {error}") from None
        self.steps = record.steps
        if not self.steps:
            raise ValueError(f"{self.path}: no step lines after the header: nothing to replay "
                             "(the session ended before its first step)")
        #: The episodes planned (at least those recorded).
        planned = header.get("episodes")
        planned = planned if type(planned) is int and 0 <= planned <= MAX_EPISODE + 1 else 0
        self.episodes = max(planned, max(step["episode"] for step in self.steps) + 1)
        seconds = header.get("step_seconds")
        #: The session's seconds between steps (a pilot's ran as fast as it could: the app's 0.3 s).
        self.step_seconds = float(seconds) if type(seconds) in (int, float) and seconds > 0 else STEP_SECONDS
        self.runs: list[Run] = []
        for i, step in enumerate(self.steps):
            if not self.runs or step["episode"] != self.runs[-1].episode:
                self.runs.append(Run(step["episode"], i, i + 1))
            else:
                self.runs[-1] = Run(step["episode"], self.runs[-1].start, i + 1)
        # after how many steps each episode line comes: after its episode's last step
        last_of = {run.episode: run.stop for run in self.runs}
        self.ends: dict[int, list[dict]] = {}
        for line in record.episodes:
            after = last_of.get(line["episode"])
            if after is None:  # its steps were lost: where they would have been
                after = next((run.start for run in self.runs if run.episode > line["episode"]), len(self.steps))
            self.ends.setdefault(after, []).append(line)
        self._presses: list[int] = []
        for run in self.runs:
            count = 0
            for step in self.steps[run.start:run.stop]:
                count += bool(step.get("pressed"))
                self._presses.append(count)
        #: The grip the user wanted for each object, where an episode ended in a grasp of it.
        self.preferred = {step.get("object"): step.get("grip") for step in self.steps if step.get("terminated")}
        #: How many steps are shown (0: none yet).
        self.cursor = 0

    # --- where the cursor is ------------------------------------------------------

    @property
    def at_end(self) -> bool:
        return self.cursor >= len(self.steps)

    @property
    def step(self) -> dict | None:
        """The last step shown."""
        return self.steps[self.cursor - 1] if self.cursor else None

    def _run_index(self) -> int:
        """The run of the last step shown (-1: none shown)."""
        if not self.cursor:
            return -1
        return next(k for k, run in enumerate(self.runs) if run.start < self.cursor <= run.stop)

    def episode_target(self, delta: int) -> int | None:
        """The cursor at the first step of the episode ``delta`` on from the
        one shown (``None``: there is no such episode in the record)."""
        if not self.cursor:  # nothing shown yet: the first episode is the next
            k = 0 if delta > 0 else -1
        else:
            k = self._run_index() + delta
        return self.runs[k].start + 1 if 0 <= k < len(self.runs) else None

    def episode_start(self, number: int) -> int | None:
        """The cursor at the first step of episode ``number`` (from 1), if it is in the record."""
        return next((run.start + 1 for run in self.runs if run.episode == number - 1), None)

    def episodes_ending(self, count: int) -> list[dict]:
        """The episode lines that come right after the first ``count`` steps."""
        return self.ends.get(count, [])

    # --- what is shown of a step -------------------------------------------------------

    def presses(self, index: int) -> int:
        """Presses in ``steps[index]``'s episode up to it, that one included."""
        return self._presses[index]

    def locked(self, step: dict) -> bool:
        """Whether only ``down`` was open after ``step`` (a press away from the
        station, until the agent is back): the mask the agent saw was ``down``
        alone, and it had not reached the station."""
        return step.get("available") == [self.task.down] and step.get("position", 0) > 0

    @staticmethod
    def plotted(step: dict) -> bool:
        """Whether the step has a value to plot (an agent outside the loop's are NaN)."""
        return all(type(step.get(k)) in (int, float) and math.isfinite(step[k]) for k in ("value", "td_error"))

    @property
    def agent_label(self) -> str:
        """The agent as the session's screen named it: a blind record's stays hidden."""
        header = self.record.header
        if "study" in header:
            return f"condition {header.get('agent')} (blind)"
        if header.get("blind"):
            return "hidden (blind session)"
        return str(header.get("agent"))

    @property
    def user_label(self) -> str:
        header = self.record.header
        user = header.get("user") or {}
        if user.get("kind") == "person":
            who = "a person"
        else:
            who = "simulated (no camera)" if header.get("fallback") else "simulated user"
        study = header.get("study")
        if isinstance(study, dict):
            return f"{study.get('participant')} ({who}), session {study.get('session')}/{study.get('sessions')}"
        return who

    @property
    def preferred_for(self) -> str:
        kind = (self.record.header.get("user") or {}).get("kind")
        return "person" if kind == "person" else "simulated user"

    def elapsed(self) -> str:
        """The time into the record of the steps shown, and of the whole, at
        the record's own pace (``step_seconds`` a step, what ×1 plays). Not the
        steps' times: they are the recording's wall clock, in which a pilot's
        whole session took a second and a paused one stood still for minutes."""
        return f"{_clock(self.cursor * self.step_seconds)}/{_clock(len(self.steps) * self.step_seconds)}"

    @property
    def shown_path(self) -> str:
        return shown_path(self.path)

    def end_text(self) -> str:
        """What the replay says at the record's end (never the agent of a blind one)."""
        done, steps = len(self.record.episodes), len(self.steps)
        end = self.record.end  # a pilot's record has none: it ends with its last episode
        if done >= self.episodes or (end is not None and end.get("complete")):
            how = "the session was complete"
        elif end is not None:
            how = "the session was quit before its last episode"
        else:
            how = "it has no end line: the session was cut off (killed, or its terminal lost)"
        return f"the end of the record: {done} of {self.episodes} episodes, {steps} steps; {how}"


def _clock(seconds: float) -> str:
    seconds = max(0, int(seconds))
    return f"{seconds // 60}:{seconds % 60:02d}"
