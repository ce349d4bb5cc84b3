"""State features: the task's, the face's, and the critic value's.

Every feature set here is binary and sparse: calling one returns the indices
of its active features (``int64``), the last of which is its bias. ``size``
is the length of the dense vector those indices point into.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from engine.landmarks import N_LANDMARKS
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


_MEAN_68 = np.full(N_LANDMARKS, 1.0 / N_LANDMARKS)


def normalise(landmarks) -> np.ndarray | None:
    """Landmarks minus their mean point, divided by their standard deviation
    (one scalar over both axes, so the face keeps its aspect ratio).

    ``None`` for a frame without a usable face: ``None`` itself, NaNs or
    infinities, or a face collapsed to a point. Any shape but (68, 2) is a
    caller's bug and raises.
    """
    centred = _centre(landmarks)
    return None if centred is None else centred[0] * centred[1]


def _centre(landmarks) -> tuple[np.ndarray, float] | None:
    """(landmarks minus their mean point, 1 / their standard deviation)."""
    if landmarks is None:
        return None
    points = np.asarray(landmarks, dtype=np.float64)
    if points.shape != (N_LANDMARKS, 2):
        raise ValueError(f"landmarks have shape {points.shape}: expected ({N_LANDMARKS}, 2) in the iBUG 68-point layout")
    centred = points - _MEAN_68 @ points
    flat = centred.ravel()
    var = (flat @ flat) / flat.size
    if not var > 1e-18:  # also catches NaN and inf
        return None
    return centred, 1.0 / math.sqrt(var)  # math: a numpy scalar's sqrt costs ~10× more


_EYES = np.zeros((2, N_LANDMARKS))
_EYES[0, 36:42] = _EYES[1, 42:48] = 1.0 / 6


def level_eyes(points: np.ndarray) -> np.ndarray:
    """Rotates a centred face about its mean so the eye centres are level."""
    left, right = _EYES @ points
    dx, dy = right - left
    norm = np.hypot(dx, dy)
    if not norm > 0:
        return points
    c, s = dx / norm, dy / norm
    return points @ np.array([[c, -s], [s, c]])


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
            centred = _centre(landmarks)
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


class ExpressionBasis:
    """A user's own main directions of facial movement, learned online.

    A running mean and covariance of the (normalised, levelled) points,
    averaged over all frames so far until that is shorter than ``1 / rate``
    frames, then exponentially; every ``every`` frames the top ``components``
    eigenvectors are refitted (each keeps its sign from the last fit, so what
    the agent learned about it still applies). Calling it with a frame
    updates the statistics and returns the frame's deviation from the mean
    on each direction, in standard deviations (``None`` before ``warmup``
    frames).
    """

    def __init__(self, dims: int, components: int, rate: float, warmup: int = 30, every: int = 20) -> None:
        self.components, self.rate, self.warmup, self.every = components, rate, warmup, every
        self.mean = np.zeros(dims)
        self.cov = np.zeros((dims, dims))
        self.frames = 0
        self.vectors: np.ndarray | None = None  # (dims, components)
        self.scale: np.ndarray | None = None  # (components,) standard deviations
        # deviations and rates not yet in ``cov``: it is only read at a refit,
        # so frames are folded in then, in one product instead of one a frame
        self._pending: list[np.ndarray] = []
        self._rates: list[float] = []

    def __call__(self, x: np.ndarray) -> np.ndarray | None:
        self.frames += 1
        rate = max(1.0 / self.frames, self.rate)
        d = x - self.mean
        self.mean += rate * d
        if self.frames > 1:
            self._pending.append(d)
            self._rates.append(rate)
        if self.frames >= self.warmup and (self.vectors is None or self.frames % self.every == 0):
            self._refit()
        if self.vectors is None:
            return None
        return (d @ self.vectors) / self.scale

    def state(self) -> dict[str, np.ndarray]:
        """What it has learned of the user's face, to save beside weights
        that were learned on it (they mean nothing on another basis)."""
        self._fold()
        state = {"mean": self.mean, "cov": self.cov, "frames": np.array(self.frames)}
        if self.vectors is not None:
            state |= {"vectors": self.vectors, "scale": self.scale}
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        for name, want in (("mean", self.mean.shape), ("cov", self.cov.shape),
                           ("vectors", (self.mean.size, self.components))):
            if name in state and state[name].shape != want:
                raise ValueError(f"expression basis {name} has shape {state[name].shape}, expected {want}")
        self.mean, self.cov, self.frames = state["mean"].copy(), state["cov"].copy(), int(state["frames"])
        self.vectors = state["vectors"].copy() if "vectors" in state else None
        self.scale = state["scale"].copy() if "scale" in state else None
        self._pending.clear()
        self._rates.clear()

    def _fold(self) -> None:
        """``cov += r (d dᵀ − cov)`` for each pending frame, in order."""
        if not self._pending:
            return
        rates = np.asarray(self._rates)
        keep = np.cumprod((1.0 - rates)[::-1])[::-1]  # what survives from each frame on
        after = np.append(keep[1:], 1.0)  # what survives of each frame's own term
        d = np.asarray(self._pending)
        self.cov = keep[0] * self.cov + (d.T * (rates * after)) @ d
        self._pending.clear()
        self._rates.clear()

    def _refit(self) -> None:
        self._fold()
        if self.vectors is None:  # the first fit: a full eigendecomposition
            values, vectors = np.linalg.eigh(self.cov)
            top, values = vectors[:, ::-1][:, : self.components], values[::-1][: self.components]
        else:
            # later fits follow the subspace from the last one (two steps of
            # subspace iteration, then Rayleigh-Ritz): ~50× cheaper than a
            # full eigh of 136 × 136, which would stall the app's step
            q = self.vectors
            for _ in range(2):
                q, _ = np.linalg.qr(self.cov @ q)
            values, rotation = np.linalg.eigh(q.T @ self.cov @ q)
            top, values = q @ rotation[:, ::-1], values[::-1]
            top *= np.where(np.einsum("ij,ij->j", top, self.vectors) < 0, -1.0, 1.0)
        self.vectors = top
        self.scale = np.sqrt(np.maximum(values, 1e-12))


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


class ConcatFeatures:
    """Several feature sets side by side (for variants that add, say, the
    current grip to the face). Each part keeps its own bias."""

    def __init__(self, *parts) -> None:
        self.parts = parts
        self._offsets = np.cumsum([0] + [p.size for p in parts[:-1]])
        self.size = int(sum(p.size for p in parts))

    def combine(self, *active: np.ndarray) -> np.ndarray:
        return np.concatenate([a + o for a, o in zip(active, self._offsets)])
