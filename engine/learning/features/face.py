"""The face's features: its landmarks, tile-coded or as they are."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from engine.landmarks import N_LANDMARKS
from engine.learning.features.face_pca import ExpressionBasis
from engine.learning.features.normalise import centre, level_eyes, normalise
from engine.learning.tiles import TileCoder

#: The 23 expressive points the face features use. The thesis keeps 23 of the
#: 68 and drops the jaw (it moves with head pose and speech, not expression);
#: it does not list them, so these are ours: the brows at both ends and the
#: middle (raise, frown), the upper and lower lids (widen, squint, blink), the
#: nose tip (a reference the cues move against), and the mouth corners and
#: lip midpoints (smile, press, open).
EXPRESSIVE_POINTS: tuple[int, ...] = (
    17, 19, 21, 22, 24, 26,  # brows: outer, middle, inner of each
    37, 38, 40, 41, 43, 44, 46, 47,  # eyelids: upper and lower of each eye
    30,  # nose tip
    48, 50, 51, 52, 54, 56, 57, 58,  # mouth: corners, upper and lower lip
)


@dataclass(frozen=True)
class FaceFeatureConfig:
    """The thesis' face features (§5.1.1): 23 points × 4 tilings × 10×10 + bias."""

    points: tuple[int, ...] = EXPRESSIVE_POINTS
    tilings: int = 4
    tiles: int = 10
    #: Tile range in normalised units (landmarks minus their mean, divided by
    #: their standard deviation over both axes). The thesis gives no range;
    #: normalised faces span about ±1.9, so ±2 covers them without waste.
    low: float = -2.0
    high: float = 2.0

    # --- variants beyond the thesis (off by default) ------------------------
    #: Rotate each face so its eyes are level before tiling: removes in-plane
    #: head roll, which mean/std normalisation keeps.
    align_eyes: bool = False
    #: Rate of a running average of each point (the user's own resting face);
    #: when > 0, points are tiled as their deviation from it, over
    #: ``±baseline_range``, so that a cue of a few hundredths of the face's
    #: size crosses tiles. 0 tiles absolute positions, as the thesis does.
    baseline: float = 0.0
    baseline_range: float = 0.25
    #: "points": each point's (x, y) tiled in 2-D, as the thesis does;
    #: "coordinates": each coordinate tiled on its own in 1-D, which
    #: generalises along every axis a cue does not move (an additive model);
    #: "linear": no tiles: the coordinates themselves (divided by
    #: ``linear_scale``) and a bias, a dense vector, so that the value is a
    #: weighted sum over all points and their noise averages out.
    #: "pca": the user's own main directions of movement, learned online
    #: (``ExpressionBasis``) over all 68 points, not ``points``: the face's
    #: deviation from its running mean projected on the top ``components``
    #: eigenvectors of its running covariance (both at rate ``pca_rate``),
    #: in standard deviations, each tiled in 1-D over ``±pca_range``. A cue
    #: moves several points together, so its projection rises above the
    #: landmark noise that swamps each point.
    tiling: str = "points"
    linear_scale: float = 0.05
    components: int = 4
    pca_range: float = 3.0
    pca_rate: float = 0.002
    #: Frames before the first basis (the face is the bias alone until then)
    #: and between refits of it.
    pca_warmup: int = 30
    pca_every: int = 5
    #: Weight of the newest frame in a running average of the (normalised,
    #: levelled) points, or with "pca" of their projections: 1 uses each
    #: frame alone, as the thesis does; less averages landmark jitter away at
    #: the cost of reacting later.
    smoothing: float = 1.0

    def __post_init__(self) -> None:
        # written so that NaN fails every check: ``--set`` parses "nan" as a number
        if self.tiling not in ("points", "coordinates", "linear", "pca"):
            raise ValueError(f"tiling must be 'points', 'coordinates', 'linear' or 'pca', got {self.tiling!r}")
        if not self.points or not all(0 <= p < N_LANDMARKS for p in self.points):
            raise ValueError(f"points must be landmark indices 0..{N_LANDMARKS - 1}, at least one, got {self.points}")
        for name in ("tiles", "tilings", "pca_warmup", "pca_every"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"{name} must be at least 1, got {getattr(self, name)}")
        for name in ("baseline_range", "linear_scale", "pca_range"):  # widths and divisors
            if not 0 < getattr(self, name) < math.inf:
                raise ValueError(f"{name} must be above 0 and finite, got {getattr(self, name)}")
        if not 0 < self.smoothing <= 1:  # 0 would keep the first frame forever; above 1 overshoots
            raise ValueError(f"smoothing must be in (0, 1] (1: each frame alone), got {self.smoothing}")
        if not 0 <= self.baseline <= 1:
            raise ValueError(f"baseline must be in [0, 1] (0: absolute positions), got {self.baseline}")
        # low and high are the tile range only of points and coordinates without a baseline
        uses_range = self.tiling in ("points", "coordinates") and self.baseline == 0
        if uses_range and not -math.inf < self.low < self.high < math.inf:
            raise ValueError(f"low must be below high, both finite, got low={self.low}, high={self.high}")
        if self.tiling == "pca" and not (1 <= self.components <= 2 * N_LANDMARKS and 0 < self.pca_rate <= 1):
            raise ValueError(f"pca tiling needs 1..{2 * N_LANDMARKS} components (got {self.components}) "
                             f"and 0 < pca_rate <= 1 (got {self.pca_rate})")


class FaceFeatures:
    """Tile-coded landmarks: ``len(points) × tilings × tiles²`` + bias (9201).

    ``__call__`` returns the active indices; with no usable face it returns
    the bias alone and sets ``last_face_present`` to ``False``.
    """

    def __init__(self, config: FaceFeatureConfig | None = None) -> None:
        self.config = c = config or FaceFeatureConfig()
        self._points = np.asarray(c.points, dtype=np.int64)
        if c.baseline > 0:
            low, high = np.full(2, -c.baseline_range), np.full(2, c.baseline_range)
        else:
            low, high = np.full(2, c.low), np.full(2, c.high)
        self._basis: ExpressionBasis | None = None  # "pca" only
        #: Dense features (a float vector) rather than active indices.
        self.dense = c.tiling == "linear"
        if self.dense:
            self.size = 2 * len(c.points) + 1
            self.bias = self.size - 1
            self.n_active = self.size
            self._bias_only = np.zeros(self.size)
            self._bias_only[-1] = 1.0
            self._resting = None
            self._smoothed = None
            self.last_face_present = False
            return
        if c.tiling == "points":
            self.coder = TileCoder([c.tiles, c.tiles], c.tilings, low, high)
            inputs = len(c.points)
        elif c.tiling == "pca":
            self._basis = ExpressionBasis(2 * N_LANDMARKS, c.components, c.pca_rate, c.pca_warmup, c.pca_every)
            low, high = np.full((c.components, 1), -c.pca_range), np.full((c.components, 1), c.pca_range)
            self.coder = TileCoder([c.tiles], c.tilings, low, high)
            inputs = c.components
        else:  # one 1-D coder per coordinate: inputs are (x0, y0, x1, y1, ...)
            low, high = np.broadcast_to(low, (len(c.points), 2)), np.broadcast_to(high, (len(c.points), 2))
            self.coder = TileCoder([c.tiles], c.tilings, low.reshape(-1, 1), high.reshape(-1, 1))
            inputs = 2 * len(c.points)
        self._inputs = inputs
        self._point_base = (np.arange(inputs) * self.coder.size)[:, None]
        self._base = self._point_base + self.coder.first_index  # (inputs, tilings)
        #: The thesis' features need no per-frame state: the fast path.
        self._plain = not (c.align_eyes or c.smoothing < 1.0 or c.baseline > 0) and c.tiling == "points"
        self.size = inputs * self.coder.size + 1
        self.bias = self.size - 1
        self.n_active = inputs * c.tilings + 1
        self._bias_only = np.array([self.bias], dtype=np.int64)
        self._resting: np.ndarray | None = None  # the running average face
        self._smoothed: np.ndarray | None = None
        self.last_face_present = False

    def __call__(self, landmarks) -> np.ndarray:
        c = self.config
        if not self.dense and self._plain:
            centred = centre(landmarks)
            self.last_face_present = centred is not None
            if centred is None:
                return self._bias_only
            active = np.empty(self.n_active, dtype=np.int64)
            active[:-1] = self.coder.codes(centred[0].take(self._points, axis=0) * centred[1], self._base).ravel()
            active[-1] = self.bias
            return active
        points = normalise(landmarks)
        self.last_face_present = points is not None
        if points is None:
            return self._bias_only
        if c.align_eyes:
            points = level_eyes(points)
        if self._basis is not None:
            z = self._basis(points.ravel())
            if z is None:
                return self._bias_only
            if c.smoothing < 1.0:
                if self._smoothed is None:
                    self._smoothed = z.copy()
                self._smoothed += c.smoothing * (z - self._smoothed)
                z = self._smoothed
            return self._tile(z)
        points = points[self._points]
        if c.smoothing < 1.0:
            if self._smoothed is None:
                self._smoothed = points.copy()
            self._smoothed += c.smoothing * (points - self._smoothed)
            points = self._smoothed
        if c.baseline > 0:
            if self._resting is None:
                self._resting = points.copy()
            deviation = points - self._resting
            self._resting += c.baseline * deviation
            points = deviation
        if self.dense:
            return np.append(points.ravel() * (1.0 / c.linear_scale), 1.0)
        return self._tile(points)

    def state(self) -> dict[str, np.ndarray]:
        """The per-user state the weights depend on (the expression basis and
        its running average; empty for every other tiling)."""
        if self._basis is None:
            return {}
        smoothed = {} if self._smoothed is None else {"smoothed": self._smoothed}
        return self._basis.state() | smoothed

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        if self._basis is not None:
            self._basis.set_state(state)
            self._smoothed = state["smoothed"].copy() if "smoothed" in state else None

    def _tile(self, points: np.ndarray) -> np.ndarray:
        if self.config.tiling != "points":
            points = points.reshape(-1, 1)
        active = np.empty(self.n_active, dtype=np.int64)
        active[:-1] = self.coder.codes(points, self._base).ravel()
        active[-1] = self.bias
        return active
