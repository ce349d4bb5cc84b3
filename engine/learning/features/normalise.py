"""A frame's landmarks made comparable across frames: centred, scaled, levelled."""

from __future__ import annotations

import math

import numpy as np

from ...landmarks import N_LANDMARKS

_MEAN_68 = np.full(N_LANDMARKS, 1.0 / N_LANDMARKS)


def normalise(landmarks) -> np.ndarray | None:
    """Landmarks minus their mean point, divided by their standard deviation
    (one scalar over both axes, so the face keeps its aspect ratio).

    ``None`` for a frame without a usable face: ``None`` itself, NaNs or
    infinities, or a face collapsed to a point. Any shape but (68, 2) is a
    caller's bug and raises.
    """
    centred = centre(landmarks)
    return None if centred is None else centred[0] * centred[1]


def centre(landmarks) -> tuple[np.ndarray, float] | None:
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


class PointFilter:
    """A frame's chosen points, normalised, then as configured: levelled and
    averaged over frames (``smoothing`` < 1: the newest frame's weight).
    ``None`` without a usable face; the array returned may be the filter's
    own, to read before the next frame."""

    def __init__(self, points, align_eyes: bool = False, smoothing: float = 1.0) -> None:
        self.points = np.asarray(points, dtype=np.int64)
        self.align_eyes, self.smoothing = align_eyes, smoothing
        self._smoothed: np.ndarray | None = None

    def __call__(self, landmarks) -> np.ndarray | None:
        points = normalise(landmarks)
        if points is None:
            return None
        if self.align_eyes:
            points = level_eyes(points)
        points = points[self.points]
        if self.smoothing < 1.0:
            if self._smoothed is None:
                self._smoothed = points.copy()
            self._smoothed += self.smoothing * (points - self._smoothed)
            points = self._smoothed
        return points
