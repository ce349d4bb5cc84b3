"""The iBUG/dlib 68-point face layout and a neutral template face.

Indices (0-based, as dlib numbers them; "left" is the image's left, the
subject's right): jaw 0–16, brows 17–21 and 22–26, nose bridge 27–30, lower
nose 31–35, eyes 36–41 and 42–47 (corner, two upper lid, corner, two lower
lid), outer lips 48–59 (48 and 54 the corners), inner lips 60–67.
"""

from __future__ import annotations

import numpy as np

N_LANDMARKS = 68

JAW = tuple(range(0, 17))
BROW_LEFT = tuple(range(17, 22))
BROW_RIGHT = tuple(range(22, 27))
NOSE_BRIDGE = tuple(range(27, 31))
NOSE_LOWER = tuple(range(31, 36))
EYE_LEFT = tuple(range(36, 42))
EYE_RIGHT = tuple(range(42, 48))
MOUTH_OUTER = tuple(range(48, 60))
MOUTH_INNER = tuple(range(60, 68))


def template_face() -> np.ndarray:
    """A neutral, frontal face in a unit box (x right, y down), shape (68, 2).

    Hand-placed to follow the iBUG layout and the proportions of dlib's mean
    shape closely enough for simulated users and tests; not a measured mean.
    """
    pts = np.zeros((N_LANDMARKS, 2))
    theta = np.pi * np.arange(17) / 16
    pts[0:17, 0] = 0.5 - 0.5 * np.cos(theta)
    pts[0:17, 1] = 0.2 + 0.78 * np.sin(theta)
    brow_x = np.linspace(0.08, 0.42, 5)
    brow_y = 0.13 - 0.05 * np.sin(np.pi * (brow_x - 0.08) / 0.34)
    pts[17:22] = np.column_stack([brow_x, brow_y])
    pts[22:27] = np.column_stack([1.0 - brow_x[::-1], brow_y[::-1]])
    pts[27:31] = [(0.5, 0.22), (0.5, 0.32), (0.5, 0.42), (0.5, 0.52)]
    pts[31:36] = [(0.40, 0.57), (0.45, 0.59), (0.5, 0.60), (0.55, 0.59), (0.60, 0.57)]
    left_eye = [(0.20, 0.24), (0.25, 0.215), (0.32, 0.215), (0.38, 0.245), (0.32, 0.265), (0.25, 0.265)]
    pts[36:42] = left_eye
    pts[42:48] = [(1.0 - x, y) for x, y in (left_eye[3], left_eye[2], left_eye[1], left_eye[0], left_eye[5], left_eye[4])]
    pts[48:60] = [
        (0.33, 0.76), (0.39, 0.73), (0.45, 0.71), (0.50, 0.72), (0.55, 0.71), (0.61, 0.73),
        (0.67, 0.76), (0.61, 0.81), (0.55, 0.835), (0.50, 0.84), (0.45, 0.835), (0.39, 0.81),
    ]
    pts[60:68] = [
        (0.36, 0.76), (0.44, 0.75), (0.50, 0.755), (0.56, 0.75),
        (0.64, 0.76), (0.56, 0.77), (0.50, 0.775), (0.44, 0.77),
    ]
    return pts


def interocular(points: np.ndarray) -> float:
    """Distance between the two eye centres, the natural unit of a face."""
    return float(np.linalg.norm(points[36:42].mean(axis=0) - points[42:48].mean(axis=0)))
