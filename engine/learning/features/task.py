"""The task's features: which object, which grip."""

from __future__ import annotations

import numpy as np


class TaskFeatures:
    """One-hot object + one-hot grip + bias: ``m + n + 1`` features.

    In the infinite setting object ids are episode counters; they take the
    slot ``id % object_slots`` (1024 by default), so no two objects of a
    session shorter than that share a slot and the weight vector stays a
    fixed size.
    """

    def __init__(self, grips: int, objects: int | None, object_slots: int = 1024) -> None:
        self.grips = grips
        self.object_slots = objects if objects is not None else object_slots
        self.size = self.object_slots + grips + 1
        self.bias = self.size - 1

    def __call__(self, obj: int, grip: int) -> np.ndarray:
        if not 0 <= grip < self.grips:
            raise ValueError(f"grip {grip} out of range: expected 0..{self.grips - 1}")
        return np.array([obj % self.object_slots, self.object_slots + grip, self.bias], dtype=np.int64)
