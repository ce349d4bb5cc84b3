"""The face encoder each ``tiling`` names; the settings are in ``face_config.py``."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .face_config import FaceFeatureConfig
from .face_pca import ExpressionTiles
from .face_points import PointTiles


class FaceEncoder(Protocol):
    """What every face encoder offers; ``FaceFeatures`` makes the one a config names."""

    config: FaceFeatureConfig
    size: int
    bias: int
    #: Features active at once.
    n_active: int
    #: Whether the last frame had a usable face (without one: the bias alone).
    last_face_present: bool

    def __call__(self, landmarks) -> np.ndarray: ...

    def state(self) -> dict[str, np.ndarray]:
        """The per-user state the weights depend on, to save beside them."""

    def set_state(self, state: dict[str, np.ndarray]) -> None: ...


_ENCODERS = {"points": PointTiles, "pca": ExpressionTiles}


# capitalised as the class it replaces, which every caller builds
def FaceFeatures(config: FaceFeatureConfig | None = None) -> FaceEncoder:
    """The face encoder ``config.tiling`` names: the thesis' by default."""
    config = config or FaceFeatureConfig()
    return _ENCODERS[config.tiling](config)
