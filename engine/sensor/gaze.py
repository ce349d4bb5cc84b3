"""Gaze from the iris points: the ``gaze`` modality's reader (issue 25).

It needs a mesh with real irises, points 468–477: the attention bundle's
(``models.BUNDLES["attention"]``) or Google's official face bundle. The
plain offline face bundle's 468–477 are copies of points 0–9; the reader
sees that and reports NaN rather than a made-up gaze.
"""

from __future__ import annotations

import numpy as np

from .models import LEFT_IRIS, RIGHT_IRIS

#: Each eye's corners in the mesh, image-left one first: (33, 133) is the
#: subject's right eye (on the image's left for a camera facing them),
#: (362, 263) the subject's left; and the iris centre in front of it.
EYES = (((33, 133), LEFT_IRIS), ((362, 263), RIGHT_IRIS))
FIELDS = ("gaze_x", "gaze_y")


def has_real_irises(mesh: np.ndarray) -> bool:
    """False for a mesh without iris points, or whose iris points are the
    plain offline bundle's placeholders (points 0–9 again)."""
    if mesh.shape[0] < RIGHT_IRIS + 5:
        return False
    iris, first = mesh[LEFT_IRIS:RIGHT_IRIS + 5, :2], mesh[0:10, :2]
    # np.allclose(iris, first, atol=1e-3)'s test, without its checks (a fifth of the reader's time)
    return not bool((np.abs(iris - first) <= 1e-3 + 1e-5 * np.abs(first)).all())


def iris_offsets(mesh: np.ndarray) -> np.ndarray:
    """(2, 2): for each eye (image-left first), the iris centre's offset
    from the midpoint of the eye's corners, in eye widths (the corners'
    distance), along the eye (x: from the image-left corner to the
    image-right one) and across it (y: 90° clockwise from x in the image,
    so down when the eyes are level)."""
    out = np.empty((2, 2))
    for k, ((a, b), iris) in enumerate(EYES):
        left, right = mesh[a, :2], mesh[b, :2]
        if left[0] > right[0]:
            left, right = right, left
        along = right - left
        width = float(np.hypot(*along))
        along /= width
        across = np.array([-along[1], along[0]])  # y is down: this is the image's "down" for a level eye
        offset = mesh[iris, :2] - (left + right) / 2
        out[k] = (offset @ along / width, offset @ across / width)
    return out


class GazeReader:
    """``reader(image, mesh) -> [gaze_x, gaze_y]``: the two eyes' mean iris
    offset (``iris_offsets``), in eye widths, + right and + down in the
    image (eye-aligned, so a tilted head does not read as looking up).
    Eyes on the camera give about 0 on both (the astronaut's: -0.02, -0.06).
    All NaN without a mesh or without real iris points. The image is not
    used: the irises come with the face landmarker's mesh."""

    fields = FIELDS

    def __call__(self, image: np.ndarray | None, mesh: np.ndarray | None) -> np.ndarray:
        if mesh is None or not has_real_irises(np.asarray(mesh)):
            return np.full(len(FIELDS), np.nan)
        offsets = iris_offsets(np.asarray(mesh, dtype=np.float64))
        if not np.isfinite(offsets).all():
            return np.full(len(FIELDS), np.nan)
        return offsets.mean(axis=0)
