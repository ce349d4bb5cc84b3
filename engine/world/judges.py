"""What a person watching the screen sees after a step (``View``), and how a
user who wants a task done judges it: each task's judge.

The tasks name their judge (``TaskConfig.judge``) and the session puts it in
every ``View``, so that the simulated user knows no task: it asks the judge
of what it sees. A judge reads of the user only what a ``Watcher`` has.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


class Patience(Protocol):
    """How many steps a user tolerates at the station and out on the track."""

    @property
    def station_patience(self) -> int: ...

    @property
    def track_patience(self) -> int: ...


class Watcher(Protocol):
    """The user who watches (a ``SimulatedUser``), as a judge reads it: what
    it wants for what is in view, and how long it has waited where."""

    station_steps: int
    track_steps: int

    @property
    def config(self) -> Patience: ...

    def wanted(self, v: View) -> int: ...


class GripJudge:
    """What a user who wants the grip task done thinks of what it sees: the
    right grip, taken straight to the object. ``user`` lends what it wants
    and how long it has waited."""

    def satisfaction(self, v: View, user: Watcher) -> float:
        """How the user feels about what it sees, in [−1, 1]."""
        right = v.grip == user.wanted(v)
        if v.grasped:
            return 1.0
        if v.locked:
            return -0.3
        if v.position == 0:
            return 0.6 if right else -0.6
        if v.last_move == "up":
            return 1.0 if right else -1.0
        return -0.8 if right else 0.4  # moving away: bad with the right grip, good with a wrong one

    def mistake(self, v: View, user: Watcher) -> bool:
        """Would the user press at what it sees?"""
        right = v.grip == user.wanted(v)
        # heading for the object with the wrong grip, or away with the right one
        if (not right and v.last_move == "up") or (right and v.last_move == "down"):
            return True
        if v.position > 0:
            # shuffling on the track: more steps out than the position gained
            # (with the wrong grip, any time out there past patience)
            wasted = user.track_steps - (0 if not right else v.position)
            return wasted > user.config.track_patience
        # throwing away the right grip, or dithering at the station
        threw_away = v.last_move == "grip" and v.previous_grip != v.grip and v.previous_grip == user.wanted(v)
        return threw_away or user.station_steps > user.config.station_patience

    def corrected(self, seen: View, now: View, user: Watcher) -> bool:
        """Has the agent, since ``seen``, undone the mistake it showed there?"""
        right = user.wanted(now)
        if seen.position > 0 or seen.last_move in ("up", "down"):
            if seen.last_move == "down" and seen.grip == right:
                return now.last_move == "up"  # moving on again
            return now.last_move == "down" or now.position == 0  # turned back
        if seen.previous_grip == right and seen.grip != right:
            return now.grip == right  # took the right grip back
        return now.position > 0  # stopped dithering


class CountingJudge:
    """What a user who wants the counting done thinks of what it sees: the
    count (``View.grip``) climbing to its number and stopping there."""

    def _number(self, v: View, user: Watcher) -> int:
        return 1 + user.wanted(v)

    def satisfaction(self, v: View, user: Watcher) -> float:
        # tense while the count climbs, relieved at the number, upset past it
        if v.grasped:
            return 1.0
        if v.last_move == "stop":
            return -0.8
        n = self._number(v, user)
        return -0.2 if v.grip < n else (0.8 if v.grip == n else -1.0)

    def mistake(self, v: View, user: Watcher) -> bool:
        # tapped past the number, stopped at the wrong one, or dawdling (the
        # agent never leaves the station: its steps there are all since the
        # question or the last press)
        return v.grip > self._number(v, user) or v.last_move == "stop" or \
            user.station_steps > 4 * v.grips + user.config.station_patience

    def corrected(self, seen: View, now: View, user: Watcher) -> bool:
        return now.last_move == "stop" and now.grasped


#: The grip task's judge (``TaskConfig.judge``), and a ``View``'s unless told.
GRIP_JUDGE = GripJudge()


@dataclass(frozen=True)
class View:
    """What a person watching the screen sees after a step."""

    object: int
    #: The grip held; in the counting task, the count so far.
    grip: int
    position: int
    #: The task's name for the move ("grip", "up", "down"; "tap", "wait",
    #: "stop"), or None at the start of an episode.
    last_move: str | None
    #: The grip held before the last action (to see a grip being thrown away).
    previous_grip: int
    locked: bool
    grasped: bool
    #: How many answers the user can prefer (the task's ``choices``: grips,
    #: or in the counting task the largest number the user may think of).
    grips: int
    track_length: int
    #: How a user who wants this task done judges what it sees (the task's).
    judge: GripJudge | CountingJudge = GRIP_JUDGE
