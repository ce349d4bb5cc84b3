"""What an agent sees: feature parts side by side, one way.

Each part has a ``size`` and is called with what the step loop has (the
task's observation and ``info``, the landmarks) and the agent's memory of
its own recent actions; it returns its active indices. ``Perception`` joins the parts and returns a ``Percept``: the
learner's features and whether a face was seen.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .face_evidence import FaceEvidence
from ..features import ConcatFeatures, FaceEncoder, TaskFeatures


@dataclass(frozen=True)
class Percept:
    #: The learner's state: its active indices.
    x: np.ndarray
    #: Whether a usable face was in view (always true for an agent without a face).
    face_present: bool = True


class GripMemory:
    """The agent's own recent history: the grip it holds, the steps since it
    last changed, and whether the user pressed since then."""

    def __init__(self) -> None:
        self.grip = 0
        self.since_change = 0
        #: Whether the user pressed since the grip last changed.
        self.pressed_since_change = False
        #: Whether this tick brought a press.
        self.pressed = False
        self._new_episode = True

    def see(self, grip: int, reward: float) -> None:
        """``reward``: what this tick brought (a press), known before the features are."""
        if self._new_episode or grip != self.grip:
            self.since_change = 0
            self.pressed_since_change = False
        else:
            self.since_change += 1
        self.pressed = reward < 0
        if self.pressed:
            self.pressed_since_change = True
        self._new_episode = False
        self.grip = grip

    def end_episode(self) -> None:
        self._new_episode = True


class FacePart:
    """The face features (the thesis' face valuing). With ``evidence``
    (``FaceEvidence``), each face is also shown to it, to learn how soon
    this user's face tells the grip."""

    def __init__(self, features: FaceEncoder, evidence: FaceEvidence | None = None, since: int = 0) -> None:
        self.features = features
        #: ``face_since``: one copy of the face features for each of steps
        #: since the grip changed at the station (0..since), and one away from it.
        self.since = since
        self.size = features.size * (since + 2 if since else 1)
        self.evidence = evidence

    def __call__(self, obs, landmarks, info, memory: GripMemory, channels: dict | None = None) -> np.ndarray:
        # with body language (``BodyLanguage``), the frame's other modalities too
        x = self.features(landmarks) if channels is None else self.features(landmarks, channels)
        if self.evidence is not None:
            self.evidence.see(self.features.last_projection, memory.grip, obs[2] == 0, memory.since_change,
                              memory.pressed)
        if self.since:
            block = min(memory.since_change, self.since) if obs[2] == 0 else self.since + 1
            x = x + block * self.features.size
        return x

    def station_rows(self, since: int) -> np.ndarray | None:
        """The features that are active only at the station ``since`` steps
        after a grip change (None: no such features, without ``since``)."""
        if not self.since:
            return None
        return np.arange(self.features.size) + min(since, self.since) * self.features.size


class TaskPart:
    """What the reward-only agent sees: the object and the grip, one-hot."""

    def __init__(self, grips: int, objects: int | None) -> None:
        self.features = TaskFeatures(grips, objects)
        self.size = self.features.size

    def __call__(self, obs, landmarks, info, memory: GripMemory) -> np.ndarray:
        return self.features(int(obs[0]), int(obs[1]))


class HistoryPart:
    """(at the station?) × (steps since the grip changed, 0..cap) × (pressed
    since then?): one-hot. The last is the memory the task agent gets from
    its object feature ("this grip was pressed"), but it carries to the next
    object."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.size = 4 * (cap + 1)

    def __call__(self, obs, landmarks, info, memory: GripMemory) -> np.ndarray:
        at_station, since, pressed = obs[2] == 0, memory.since_change, memory.pressed_since_change
        return np.array([(2 * int(pressed) + int(at_station)) * (self.cap + 1) + min(since, self.cap)],
                        dtype=np.int64)

    def station_rows(self, since: int) -> np.ndarray:
        """The features of being at the station ``since`` steps after a grip change (pressed or not)."""
        return np.array([(2 * pressed + 1) * (self.cap + 1) + min(since, self.cap) for pressed in (0, 1)])


class OraclePart:
    """The oracle's privileged sight, from the task's ``info``: whether its
    grip is the user's, whether it is at the station and which grip it holds
    (so re-selecting it can be learned to be a no-op). One feature of
    4 × grips, no bias, nothing shared between states."""

    def __init__(self, grips: int) -> None:
        self.grips = grips
        self.size = 4 * grips

    def __call__(self, obs, landmarks, info, memory: GripMemory) -> np.ndarray:
        return np.array([(2 * bool(info["grip_is_right"]) + (obs[2] == 0)) * self.grips + obs[1]])


class Perception:
    """Parts side by side, each in its own block of indices."""

    def __init__(self, *parts) -> None:
        self.parts = parts
        self.size = int(sum(p.size for p in parts))
        #: The face features (``None`` for an agent without a face): their
        #: per-user state is saved and handed over with the weights.
        self.face = next((p.features for p in parts if isinstance(p, FacePart)), None)
        self._blocks = ConcatFeatures(*parts)

    def station_rows(self, since: int) -> list[np.ndarray]:
        """Per part that has them, the features active only at the station
        ``since`` steps after a grip change (``FacePart`` and ``HistoryPart``:
        what ``wait_carry`` copies)."""
        rows, offset = [], 0
        for part in self.parts:
            own = getattr(part, "station_rows", None)
            found = own(since) if own is not None else None
            rows.append(None if found is None else found + offset)
            offset += part.size
        return rows

    def __call__(self, obs, landmarks, info, memory: GripMemory, channels: dict | None = None) -> Percept:
        parts = self.parts
        if channels is not None and self.face is not None:  # the face part reads them (the face is first)
            first = parts[0](obs, landmarks, info, memory, channels)
            x = first if len(parts) == 1 else self._blocks.combine(
                first, *(part(obs, landmarks, info, memory) for part in parts[1:]))
        elif len(parts) == 1:
            x = parts[0](obs, landmarks, info, memory)
        else:
            x = self._blocks.combine(*(part(obs, landmarks, info, memory) for part in parts))
        return Percept(x, True if self.face is None else self.face.last_face_present)
