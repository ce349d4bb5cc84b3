"""The landmarks' positions, tile-coded per point in 2-D (the thesis)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .face_tiles import TiledFace
from .normalise import PointFilter, centre
from ..tiles import TileCoder

if TYPE_CHECKING:
    from .face_config import FaceFeatureConfig


class PointTiles(TiledFace):
    """``tiling="points"``: each point's (x, y) tiled in 2-D, as the thesis
    does: ``len(points) × tilings × tiles²`` + bias (9201)."""

    def __init__(self, config: FaceFeatureConfig) -> None:
        c = config
        low, high = np.full(2, c.low), np.full(2, c.high)
        super().__init__(c, TileCoder([c.tiles, c.tiles], c.tilings, low, high), len(c.points))
        self._points = np.asarray(c.points, dtype=np.int64)
        self._filter = PointFilter(c.points, c.align_eyes, c.smoothing)
        #: The thesis' features need no per-frame state: the fast path.
        self._plain = not (c.align_eyes or c.smoothing < 1.0)

    def __call__(self, landmarks) -> np.ndarray:
        if self._plain:
            centred = centre(landmarks)
            self.last_face_present = centred is not None
            if centred is None:
                return self._bias_only
            active = np.empty(self.n_active, dtype=np.int64)
            active[:-1] = self.coder.codes(centred[0].take(self._points, axis=0) * centred[1], self._base).ravel()
            active[-1] = self.bias
            return active
        points = self._filter(landmarks)
        self.last_face_present = points is not None
        return self._bias_only if points is None else self._tile(points)
