"""The landmarks' positions, tile-coded: per point in 2-D (the thesis), or per coordinate in 1-D."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .face_tiles import TiledFace
from .normalise import PointFilter, centre
from ..tiles import TileCoder

if TYPE_CHECKING:
    from .face import FaceFeatureConfig


def _tile_range(c: FaceFeatureConfig) -> tuple[np.ndarray, np.ndarray]:
    """An (x, y) range: around the resting face with a baseline, else [low, high]."""
    if c.baseline > 0:
        return np.full(2, -c.baseline_range), np.full(2, c.baseline_range)
    return np.full(2, c.low), np.full(2, c.high)


class PointTiles(TiledFace):
    """``tiling="points"``: each point's (x, y) tiled in 2-D, as the thesis
    does: ``len(points) × tilings × tiles²`` + bias (9201)."""

    def __init__(self, config: FaceFeatureConfig) -> None:
        c = config
        low, high = _tile_range(c)
        super().__init__(c, TileCoder([c.tiles, c.tiles], c.tilings, low, high), len(c.points))
        self._points = np.asarray(c.points, dtype=np.int64)
        self._filter = PointFilter(c.points, c.align_eyes, c.smoothing, c.baseline)
        #: The thesis' features need no per-frame state: the fast path.
        self._plain = not (c.align_eyes or c.smoothing < 1.0 or c.baseline > 0)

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


class CoordinateTiles(TiledFace):
    """``tiling="coordinates"``: each coordinate tiled on its own in 1-D:
    ``2 len(points) × tilings × tiles`` + bias."""

    def __init__(self, config: FaceFeatureConfig) -> None:
        c = config
        low, high = _tile_range(c)
        shape = (len(c.points), 2)  # inputs are (x0, y0, x1, y1, ...)
        low, high = np.broadcast_to(low, shape).reshape(-1, 1), np.broadcast_to(high, shape).reshape(-1, 1)
        super().__init__(c, TileCoder([c.tiles], c.tilings, low, high), 2 * len(c.points))
        self._filter = PointFilter(c.points, c.align_eyes, c.smoothing, c.baseline)

    def __call__(self, landmarks) -> np.ndarray:
        points = self._filter(landmarks)
        self.last_face_present = points is not None
        return self._bias_only if points is None else self._tile(points.reshape(-1, 1))
