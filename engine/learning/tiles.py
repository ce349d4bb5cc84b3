"""Grid tile coding, vectorised over a batch of inputs.

As in Sutton's ``tiles3``: each tiling is a grid over the input range,
displaced from the others by a fraction of a tile so that together they
resolve finer than any one of them. Displacements are asymmetric (the
``1, 3, 5, …`` vector of Miller & Glanz) so that tilings do not all shift
along the diagonal. A tiling has exactly ``prod(tiles)`` tiles: the edge
tiles absorb the displacement, and inputs outside ``[low, high]`` are
clipped onto the edge, so every input activates exactly one tile per tiling.

The coder returns active indices, never a dense vector.
"""

from __future__ import annotations

import numpy as np


class TileCoder:
    """Codes inputs of shape ``(..., d)`` into indices of shape ``(..., tilings)``.

    ``low`` and ``high`` broadcast against the input, so a batch of points can
    each have their own range (shape ``(k, d)``) or share one (shape ``(d,)``).
    """

    def __init__(self, tiles, tilings: int, low, high) -> None:
        self.tiles = np.atleast_1d(np.asarray(tiles, dtype=np.int64))
        self.dims = len(self.tiles)
        if tilings < 1:
            raise ValueError(f"tilings must be at least 1, got {tilings}")
        if np.any(self.tiles < 1):
            raise ValueError(f"tiles per dimension must be at least 1, got {self.tiles.tolist()}")
        self.tilings = int(tilings)
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        if self.low.shape[-1:] not in ((), (1,), (self.dims,)) and self.low.ndim:
            raise ValueError(f"low has shape {self.low.shape}; its last axis must be {self.dims}")
        if np.any(self.high <= self.low):
            raise ValueError("every high must be greater than its low")
        self.tiles_per_tiling = int(np.prod(self.tiles))
        self.size = self.tilings * self.tiles_per_tiling
        # x * scale + shift maps [low, high] onto [0, tiles]
        self._scale = self.tiles / (self.high - self.low)
        self._shift = -self.low * self._scale
        displacement = 2 * np.arange(self.dims) + 1
        # offsets[j, i]: tiling j's shift along dimension i, in tiles, in [0, 1)
        self._offsets = (np.arange(self.tilings)[:, None] * displacement[None, :] / self.tilings) % 1.0
        strides = np.ones(self.dims, dtype=np.int64)
        for i in range(self.dims - 2, -1, -1):
            strides[i] = strides[i + 1] * self.tiles[i + 1]
        self._strides = strides
        #: ``first_index[j]``: the index of tiling j's first tile, which
        #: ``codes`` adds to a tile's place within its tiling.
        self.first_index = np.arange(self.tilings, dtype=np.int64) * self.tiles_per_tiling
        self._top = (self.tiles - 1).astype(np.float64)
        # where each tiling's grid starts, per input: (..., tilings, d)
        self._start = self._shift[..., None, :] + self._offsets

    def indices(self, x) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.shape[-1:] != (self.dims,):
            raise ValueError(f"input has shape {x.shape}; its last axis must be {self.dims}")
        if np.isnan(x).any():
            raise ValueError("input contains NaN: a tile coder cannot place it")
        return self.codes(x)

    def codes(self, x: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """``indices`` without the checks, for callers that made ``x``
        themselves; ``base`` replaces ``first_index`` (a caller that lays
        several coders side by side passes it shifted by each one's offset)."""
        # (..., tilings, d) grid coordinates. Clipping after the shift is the
        # same as clipping x to [low, high] first: the edge tiles absorb both.
        coords = (x * self._scale)[..., None, :] + self._start
        np.minimum(coords, self._top, out=coords)  # faster than np.clip
        np.maximum(coords, 0.0, out=coords)
        return coords.astype(np.int64) @ self._strides + (self.first_index if base is None else base)
