"""Face motion: dense optical flow in small regions anchored on the face
mesh, the head's own motion taken out (issue 25's ``motion`` modality).

A landmark model smooths away a brow lowered by a few pixels or lips
pressed together (``bench sensor``: MediaPipe's points keep 0.09-0.30 of
them); the pixels themselves still move. ``FaceMotionReader`` computes
the optical flow between the last frame and this one on a grey crop around
the face (scaled to a fixed inter-ocular distance, ``METHODS``) in a small
window round each anchor point of a region (OpenCV's pyramidal
Lucas-Kanade: one flow a window, solved over its pixels), averages each
region's, and takes out the head's own motion: a similarity (shift, scale, roll)
fitted robustly to the flow at points no expression moves (the nose, the
temples: ``RIGID``) is subtracted everywhere. What is left is in
inter-ocular distances (IOD) per frame, in the face's own axes (its eye line
is x).

The ten fields, two a region:

- ``brows``, ``eye_corners``, ``mouth_corners`` (paired regions): ``dx`` is
  + *away from the face's midline* on both sides (the two sides' outward
  motion averaged; in image axes a symmetric movement such as the inner
  brows drawn together would cancel), ``dy`` + down as the image's axis;
- ``glabella``: ``dx`` + its two sides apart (- drawn together, as a frown
  does), ``dy`` + down;
- ``lips``: ``dx`` + to the image's right, ``dy`` + the lips *closing* (the
  upper lip down less the lower lip's down, halved; pressing them together
  moves them towards each other and would cancel in image axes).

``reset()`` starts a session: the first frame with a face after it (or
after a frame without one) reads all zeros, having nothing to move from.
A frame without a face reads all NaN.

Two choices were made by measurement (``bench sensor``'s
``channels.motion``, docs/results/body-language.md):

- Lucas-Kanade in the anchors' windows, not DIS's dense flow averaged over
  them (``method="dis"``, kept to compare): on the rendered faces DIS's
  patches, wider than a lip, smear a lip press into the still mouth line and
  kept about 0.35 of it and 0.55-0.63 of a brow lowering, at any crop size and
  patch setting tried; Lucas-Kanade keeps about two thirds and 0.8-0.9, in
  the same 1-1.5 ms.
- The flow between consecutive frames, not the displacement accumulated since
  the session's start (``accumulate=True``, kept to compare): both carry the
  same share of a cue over the frames it comes on in (the sum is the
  accumulated displacement), and only the accumulated one reads a cue while
  it is held; but summing adds up every frame's error with nothing to pull
  it back, and on the rendered faces the sum had drifted by several times a
  full cue within a few hundred frames (``motion_accumulated_drift_iod``),
  mostly from the head's turns and nods, which a 2-D similarity does not
  take out. A held cue reads 0 after its onset: the agent sees it come.
"""

from __future__ import annotations

import numpy as np

from .modalities import MODALITIES

FIELDS = MODALITIES["motion"].fields

#: Mesh points whose window the flow is averaged in, per region: left side
#: (the image's), then right for paired regions; upper, then lower lip for
#: ``lips``. Brows: the iBUG brow points; glabella: between the inner brows'
#: lower edges (55, 285); eye corners: outer and inner
#: (33, 133 / 362, 263); mouth corners: 61 / 291; lips: 37, 0, 267 over
#: 84, 17, 314 (outer lip, both sides of the midline).
REGIONS: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    "brows": ((70, 63, 105, 66, 107), (336, 296, 334, 293, 300)),
    "glabella": ((55,), (285,)),
    "eye_corners": ((33, 133), (362, 263)),
    "mouth_corners": ((61,), (291,)),
    "lips": ((37, 0, 267), (84, 17, 314)),
}

#: Points no expression moves, whose flow is the head's: the nose's bridge,
#: tip and wings, and the temples and the jaw's top (the face's outline at
#: the eyes' height).
RIGID: tuple[int, ...] = (168, 6, 197, 195, 5, 4, 129, 358, 127, 356, 234, 454, 93, 323)

#: Per method, the crop's scale (inter-ocular distance in pixels; a 640×480
#: webcam's face is 50-80) and the half-width of the window the flow is
#: estimated in round each anchor (IOD), as measured best (the module's
#: docstring): "lk", OpenCV's pyramidal Lucas-Kanade, solves for one flow in
#: each anchor's window; "dis", OpenCV's DIS dense flow on the whole crop
#: (its ultrafast preset), is averaged over the same windows.
METHODS: dict[str, tuple[float, float]] = {"lk": (60.0, 0.07), "dis": (32.0, 0.08)}

#: The regions' anchor points in ``REGIONS``' order (what ``motion_fields`` takes).
ANCHORS: tuple[int, ...] = tuple(i for first, second in REGIONS.values() for i in first + second)


#: The mesh points of each eye (the iBUG eye points 36-41, 42-47), whose
#: means are the eye centres the IOD and the face's axes are taken from.
_LEFT_EYE = np.array((33, 160, 158, 133, 153, 144), dtype=np.intp)
_RIGHT_EYE = np.array((362, 385, 387, 263, 373, 380), dtype=np.intp)


def _eye_centres(mesh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return mesh[_LEFT_EYE, :2].mean(axis=0), mesh[_RIGHT_EYE, :2].mean(axis=0)


def _face_axes(mesh: np.ndarray) -> tuple[float, np.ndarray]:
    """The inter-ocular distance (pixels) and the 2×2 turn from the image's
    axes to the face's (its eye line is x)."""
    left, right = _eye_centres(mesh)
    d = right - left
    iod = float(np.hypot(d[0], d[1]))
    c, s = d / iod
    return iod, np.array([[c, s], [-s, c]])


def _field_weights() -> np.ndarray:
    """(10, n, 2): each field as weights on the ``ANCHORS``' motion in the
    face's axes, as ``motion_fields`` combines them (each side's mean, the
    two sides' half sum or half difference)."""
    weights = np.zeros((len(FIELDS), len(ANCHORS), 2))
    k = 0
    for r, (name, (first, second)) in enumerate(REGIONS.items()):
        a, b = slice(k, k + len(first)), slice(k + len(first), k + len(first) + len(second))
        k += len(first) + len(second)
        wa, wb = 0.5 / len(first), 0.5 / len(second)
        if name == "lips":  # upper over lower: + right, + closing
            weights[2 * r, a, 0], weights[2 * r, b, 0] = wa, wb
            weights[2 * r + 1, a, 1], weights[2 * r + 1, b, 1] = wa, -wb
        else:  # left side, right side: + outward, + down
            weights[2 * r, a, 0], weights[2 * r, b, 0] = -wa, wb
            weights[2 * r + 1, a, 1], weights[2 * r + 1, b, 1] = wa, wb
    return weights.reshape(len(FIELDS), -1)


_WEIGHTS = _field_weights()


def motion_fields(moved: np.ndarray, mesh: np.ndarray) -> np.ndarray:
    """The ten fields of the ``ANCHORS``' motion ``moved`` ((n, 2) image
    pixels) on the face ``mesh``: in the face's axes (its eye line is x),
    in IOD, each region's two sides combined as the module's docstring says:
    ``brows_dx`` is (the right side's mean dx - the left's) / 2, ``brows_dy``
    their sum / 2; for the lips, (upper + lower) / 2 and (upper - lower) / 2."""
    iod, turn = _face_axes(np.asarray(mesh, dtype=np.float64))
    return _fields(np.asarray(moved, dtype=np.float64), iod, turn)


def _fields(moved: np.ndarray, iod: float, turn: np.ndarray) -> np.ndarray:
    return _WEIGHTS @ (moved @ (turn.T / iod)).ravel()


class FaceMotionReader:
    """The ``motion`` modality's reader (see the module's docstring)."""

    fields = FIELDS

    def __init__(self, method: str = "lk", accumulate: bool = False) -> None:
        import cv2

        if method not in METHODS:
            raise ValueError(f"unknown flow method {method!r}: expected one of {', '.join(METHODS)}")
        self._cv2 = cv2
        self.method = method
        self._crop_iod, self._window_iod = METHODS[method]
        self._flow = cv2.DISOpticalFlow_create(cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST) if method == "dis" else None
        self.accumulate = accumulate
        self._anchors = np.array(ANCHORS + RIGID, dtype=np.intp)
        self._n_regions = len(ANCHORS)
        self.reset()

    def reset(self) -> None:
        self._previous: np.ndarray | None = None  # the last frame with a face (grey, whole)
        self._total = np.zeros(len(FIELDS))

    def __call__(self, image, mesh) -> np.ndarray:
        if mesh is None or image is None:
            self._previous = None
            return np.full(len(FIELDS), np.nan)
        cv2 = self._cv2
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        previous, self._previous = self._previous, grey
        if previous is None or previous.shape != grey.shape:
            self._total = np.zeros(len(FIELDS))
            return self._total.copy()
        mesh = np.asarray(mesh, dtype=np.float64)
        iod, turn = _face_axes(mesh)
        if not iod > 1.0:  # a degenerate mesh: nothing to measure in
            return np.full(len(FIELDS), np.nan)
        scale = self._crop_iod / iod
        points = mesh[self._anchors, :2]
        margin = 0.3 * iod
        h, w = grey.shape
        low, high = points.min(axis=0), points.max(axis=0)
        x0, y0 = (min(max(int(np.floor(v - margin)), 0), top - 1) for v, top in zip(low, (w, h)))
        x1, y1 = (min(max(int(np.ceil(v + margin)), start + 2), top) for v, start, top in zip(high, (x0, y0), (w, h)))
        size = (max(8, int(round((x1 - x0) * scale))), max(8, int(round((y1 - y0) * scale))))
        a = cv2.resize(previous[y0:y1, x0:x1], size, interpolation=cv2.INTER_AREA)
        b = cv2.resize(grey[y0:y1, x0:x1], size, interpolation=cv2.INTER_AREA)
        sx, sy = (size[0] / (x1 - x0)), (size[1] / (y1 - y0))
        at = (points - (x0, y0)) * (sx, sy)
        half = max(1, int(round(self._window_iod * self._crop_iod)))
        if self._flow is None:
            found, status, _ = cv2.calcOpticalFlowPyrLK(a, b, at.astype(np.float32), None,
                                                        winSize=(2 * half + 1, 2 * half + 1), maxLevel=2)
            moved = found.astype(np.float64) - at
            moved[status[:, 0] == 0] = 0.0  # lost (textureless or out of the crop): read as still
        else:
            flow = self._flow.calc(a, b, None)  # crop pixels, previous -> this frame
            # the mean flow in a window round each anchor: a box filter, sampled
            flow = cv2.blur(flow, (2 * half + 1, 2 * half + 1), borderType=cv2.BORDER_REPLICATE)
            ij = np.clip(np.round(at).astype(int), 0, [size[0] - 1, size[1] - 1])
            moved = flow[ij[:, 1], ij[:, 0]].astype(np.float64)
        # the head's own motion: a similarity fitted to the rigid points' flow (a full
        # affine, which would follow a turn's foreshortening too, left no less of it)
        rigid = slice(self._n_regions, None)
        head, _ = cv2.estimateAffinePartial2D(at[rigid], at[rigid] + moved[rigid], method=cv2.LMEDS)
        if head is not None:
            moved = moved - (at @ head[:, :2].T + head[:, 2] - at)
        fields = _fields(moved[: self._n_regions] / (sx, sy), iod, turn)
        if self.accumulate:
            self._total = self._total + fields
            return self._total.copy()
        return fields
