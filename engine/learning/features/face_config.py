"""The face features' settings: which points, how they are tiled, and the variants.

Below the encoders, which read them; ``face.py`` builds the encoder a ``tiling`` names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...landmarks import N_LANDMARKS

#: The encoders a ``tiling`` may name (``face.py`` maps each to its class).
TILINGS: tuple[str, ...] = ("points", "pca")

#: The 23 expressive points the face features use: the thesis' count, our
#: choice (it lists none), no jaw. Why these: docs/features.md.
EXPRESSIVE_POINTS: tuple[int, ...] = (
    17, 19, 21, 22, 24, 26,  # brows: outer, middle, inner of each
    37, 38, 40, 41, 43, 44, 46, 47,  # eyelids: upper and lower of each eye
    30,  # nose tip
    48, 50, 51, 52, 54, 56, 57, 58,  # mouth: corners, upper and lower lip
)


@dataclass(frozen=True)
class FaceFeatureConfig:
    """The thesis' face features (§5.1.1): 23 points × 4 tilings × 10×10 + bias.

    The variants, and why each exists: docs/features.md.
    """

    points: tuple[int, ...] = EXPRESSIVE_POINTS
    tilings: int = 4
    tiles: int = 10
    #: Tile range in normalised units (see ``normalise``); the thesis gives
    #: none, and normalised faces span about ±1.9.
    low: float = -2.0
    high: float = 2.0

    # --- variants beyond the thesis (off by default) ------------------------
    #: Rotate each face so its eyes are level: removes in-plane head roll.
    align_eyes: bool = False
    #: The encoder: "points", each point's (x, y) tiled in 2-D over
    #: [``low``, ``high``] (the thesis); "pca", the face (all 68 points) on
    #: its top ``components`` directions of movement, learned online at
    #: ``pca_rate``, in standard deviations, tiled in 1-D over ``±pca_range``.
    tiling: str = "points"
    components: int = 4
    pca_range: float = 3.0
    pca_rate: float = 0.002
    #: Frames before the first basis (the face is the bias alone until then)
    #: and between refits of it.
    pca_warmup: int = 30
    pca_every: int = 5
    #: Weight of the newest frame in a running average of the points (with
    #: "pca", of their projections): 1 uses each frame alone, as the thesis
    #: does; less averages jitter away but reacts later.
    smoothing: float = 1.0

    def __post_init__(self) -> None:
        # written so that NaN fails every check: ``--set`` parses "nan" as a number
        if self.tiling not in TILINGS:
            raise ValueError(f"tiling must be 'points' or 'pca', got {self.tiling!r}")
        if not self.points or not all(0 <= p < N_LANDMARKS for p in self.points):
            raise ValueError(f"points must be landmark indices 0..{N_LANDMARKS - 1}, at least one, got {self.points}")
        for name in ("tiles", "tilings", "pca_warmup", "pca_every"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        if not 0 < self.pca_range < math.inf:
            raise ValueError(f"pca_range must be above 0 and finite, got {self.pca_range}")
        if not 0 < self.smoothing <= 1:  # 0 would keep the first frame forever; above 1 overshoots
            raise ValueError(f"smoothing must be in (0, 1] (1: each frame alone), got {self.smoothing}")
        # low and high are the tile range only of points
        if self.tiling == "points" and not -math.inf < self.low < self.high < math.inf:
            raise ValueError(f"low must be below high, both finite, got low={self.low}, high={self.high}")
        if self.tiling == "pca" and not (1 <= self.components <= 2 * N_LANDMARKS and 0 < self.pca_rate <= 1):
            raise ValueError(f"pca tiling needs 1..{2 * N_LANDMARKS} components (got {self.components}) "
                             f"and 0 < pca_rate <= 1 (got {self.pca_rate})")
