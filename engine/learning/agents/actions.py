"""Action-side wrappers: between the task's action mask and the learner's
actions, in the order the agent lists them (masks inwards, actions out)."""

from __future__ import annotations

import numpy as np

from .face_evidence import FaceEvidence
from .perception import GripMemory


class WaitForFace:
    """At the station, after every grip change (and at the start of an
    episode), only re-selecting the held grip for ``steps`` steps, so the
    user's face has time to react (§5.2.3). With ``evidence``
    (``FaceEvidence``), ``steps`` holds only until it knows this user: then
    the wait is as long as this user's face takes to tell the grip, or none
    for a face that tells nothing, and each waited step is shown to it, to
    learn whether this user presses at waiting. With ``say``
    (``face_say=earned``), only as far as the face has earned its say with
    this user."""

    def __init__(self, steps: int, memory: GripMemory, evidence: FaceEvidence | None = None, say=None) -> None:
        self.steps = steps
        self.memory = memory
        self.evidence = evidence
        #: The face's say (``EarnedFaceSarsa.say``): a face without one is not waited for.
        self.say = say
        self._waited = False  # the last step was a forced wait

    @property
    def wait(self) -> int:
        """Steps to wait now."""
        wait = self.steps if self.evidence is None else self.evidence.wait
        return wait if self.say is None else round(wait * self.say())

    def mask(self, mask: np.ndarray) -> np.ndarray:
        memory = self.memory
        if self._waited and self.evidence is not None:
            self.evidence.waited_step(memory.pressed)
        grip = memory.grip
        self._waited = bool(memory.since_change < self.wait and mask[grip])
        if self._waited:
            waiting = np.zeros_like(mask)
            waiting[grip] = 1
            return waiting
        return mask

    def action(self, action: int) -> int:
        return action


class RelativeGrips:
    """Grip actions relative to the grip held: keep, next, the one after…
    The task still receives grip_k."""

    def __init__(self, grips: int, memory: GripMemory) -> None:
        self.grips = grips
        self.memory = memory

    def mask(self, mask: np.ndarray) -> np.ndarray:
        order = (self.memory.grip + np.arange(self.grips)) % self.grips
        return np.concatenate([mask[order], mask[self.grips:]])

    def action(self, action: int) -> int:
        return (self.memory.grip + action) % self.grips if action < self.grips else action
