"""The actor's features in Chapter 6: the critic's value, tile-coded."""

from __future__ import annotations

import numpy as np

from ..tiles import TileCoder


class ValueFeatures:
    """The actor's state in Chapter 6: the critic's value estimate, tile-coded
    in one dimension (clipped to ``[low, high]``), plus bias."""

    def __init__(self, low: float = -2.0, high: float = 0.5, tiles: int = 10, tilings: int = 8) -> None:
        self.coder = TileCoder([tiles], tilings, [low], [high])
        self.size = self.coder.size + 1
        self.bias = self.size - 1

    def __call__(self, value: float) -> np.ndarray:
        if not np.isfinite(value):
            raise ValueError(f"critic value {value!r} is not finite")
        return np.append(self.coder.indices([value]), self.bias)
