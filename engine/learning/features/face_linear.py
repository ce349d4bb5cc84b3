"""The landmarks' coordinates themselves: a dense, linear face."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .normalise import PointFilter

if TYPE_CHECKING:
    from .face import FaceFeatureConfig


class DenseCoordinates:
    """``tiling="linear"``: no tiles, the points' coordinates divided by
    ``linear_scale``, then a bias of 1: a float vector of ``2 len(points) + 1``."""

    dense = True

    def __init__(self, config: FaceFeatureConfig) -> None:
        self.config = c = config
        self.size = 2 * len(c.points) + 1
        self.bias = self.size - 1
        self.n_active = self.size
        self._bias_only = np.zeros(self.size)
        self._bias_only[-1] = 1.0
        self._filter = PointFilter(c.points, c.align_eyes, c.smoothing, c.baseline)
        self.last_face_present = False

    def __call__(self, landmarks) -> np.ndarray:
        points = self._filter(landmarks)
        self.last_face_present = points is not None
        if points is None:
            return self._bias_only
        return np.append(points.ravel() * (1.0 / self.config.linear_scale), 1.0)

    def state(self) -> dict[str, np.ndarray]:
        """The per-user state the weights depend on: none."""
        return {}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        pass
