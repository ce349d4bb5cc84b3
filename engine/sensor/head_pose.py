"""Head pose from the face mesh: yaw, pitch, roll and distance (issue 25's
``head`` modality).

``HeadPoseReader`` fits a canonical 3-D face to the mesh's 2-D points with
OpenCV's ``solvePnP`` (a plausible webcam: focal length the image's width,
the principal point its centre, no distortion) and reads the rotation as
three angles (``angles``) and the face's distance from the camera against
the session's first face (``distance``: + leaning in). ``head_pose_from_ibug``
does the same from 68 iBUG points (the renderer's tests use it: they know
the 68 points a face was drawn with, not a mesh).

The angles are those of ``rotation`` in the camera's frame (x right, y down,
z away from the camera): ``yaw`` + turns the face to the image's right (the
nose moves right), ``pitch`` + nods it down (the nose tip moves down), and
``roll`` turns the image of the face as ``FacePose.roll`` does (+ from +x
towards +y). The renderer draws a pose with the same ``rotation`` and the
same canonical face, so what it draws and what this reads agree by
construction; what MediaPipe makes of the drawn face is what is measured.
"""

from __future__ import annotations

import numpy as np

from .modalities import MODALITIES

#: MediaPipe's canonical face, the points of it this module uses: mesh index
#: -> (x, y, z) in centimetres, x to the image's right, y up, z towards the
#: camera (a face looking into it). Source: the ``canonical_mesh`` of
#: ``mediapipe/tasks/cc/vision/face_geometry/data/geometry_pipeline_metadata_landmarks.pbtxt``
#: in google-ai-edge/mediapipe (commit a0a8f4d, Apache-2.0, the MediaPipe
#: Authors), whose vertex_buffer holds 468 vertices of 5 floats (x y z u v);
#: each vertex is floats 5i..5i+2. The ``mediapipe==0.10.21`` wheel does not
#: ship the file (its face_geometry/data holds only an ``__init__.py``; the
#: metadata is read from an official ``.task`` bundle, which the offline build
#: has not). Extracted once: all 468 vertices read, checked mirror-symmetric
#: (every vertex off the midline has its mirror image) and against the
#: offline bundle's mesh on both photos (a 3-D similarity fit leaves a median
#: 6 px, against 38 px with the indices shifted by one); kept here are the
#: 68 points of ``IBUG_FROM_MESH`` and MediaPipe's own pose points
#: (``POSE_POINTS``).
CANONICAL_FACE: dict[int, tuple[float, float, float]] = {
    0: (0.000000, -3.406404, 5.979507), 2: (0.000000, -2.089024, 6.058267), 4: (0.000000, -0.463170, 7.586580),
    5: (0.000000, 0.365669, 7.242870), 6: (0.000000, 2.473255, 5.788627), 10: (0.000000, 8.261778, 4.481535),
    13: (0.000000, -3.994436, 5.219482), 14: (0.000000, -4.542400, 5.404754), 17: (0.000000, -5.365123, 5.535441),
    33: (-4.445859, 2.663991, 3.173422), 37: (-0.711452, -3.329355, 5.877044), 39: (-1.431615, -3.500953, 5.496189),
    54: (-6.279331, 6.615427, 1.425850), 58: (-6.719682, -4.788645, -1.745401), 61: (-2.456206, -4.342621, 4.283884),
    63: (-4.985894, 4.802461, 3.751977), 66: (-2.760292, 5.100971, 5.015990), 67: (-3.523964, 8.005976, 3.729163),
    70: (-5.720968, 4.254584, 2.830852), 75: (-1.043625, -1.464973, 5.662455), 78: (-2.153084, -4.276322, 4.038093),
    82: (-0.533422, -3.993222, 5.138202), 84: (-0.699606, -5.291850, 5.448304), 87: (-0.583218, -4.517982, 5.339869),
    91: (-1.838624, -4.828746, 4.823737), 93: (-7.542244, -1.049282, -2.431321), 97: (-0.597442, -2.013686, 5.866456),
    105: (-3.986562, 5.109487, 4.466315), 107: (-1.395634, 5.011963, 5.316032), 117: (-5.258659, 0.945811, 2.974312),
    119: (-3.300681, 0.861641, 3.872784), 121: (-1.820731, 1.467954, 4.224124), 127: (-7.743095, 2.364999, -2.005167),
    129: (-1.785794, -0.978284, 4.850470), 132: (-7.270895, -2.890917, -2.252455), 133: (-1.856432, 2.585245, 3.757904),
    136: (-5.085276, -7.178590, 0.714711), 143: (-6.407571, 2.236021, 1.560843), 144: (-3.670075, 2.360153, 3.635230),
    147: (-6.234883, -1.944430, 1.663542), 148: (-1.292924, -9.295920, 4.094063), 149: (-3.210651, -8.533278, 2.802001),
    152: (0.000000, -9.403378, 4.264492), 153: (-2.724032, 2.315802, 3.777151), 158: (-2.724032, 2.961810, 3.871767),
    160: (-3.670075, 2.927714, 3.724325), 168: (0.000000, 3.271027, 5.236015), 172: (-5.940524, -6.223629, -0.631468),
    197: (0.000000, 1.728369, 6.316750), 198: (-1.246815, 0.230297, 5.681036), 205: (-3.832928, -1.537326, 4.137731),
    234: (-7.664182, 0.673132, -2.435867), 263: (4.445859, 2.663991, 3.173422), 267: (0.711452, -3.329355, 5.877044),
    269: (1.431615, -3.500953, 5.496189), 284: (6.279331, 6.615427, 1.425850), 288: (6.719682, -4.788645, -1.745401),
    291: (2.456206, -4.342621, 4.283884), 293: (4.985894, 4.802461, 3.751977), 296: (2.760292, 5.100971, 5.015990),
    297: (3.523964, 8.005976, 3.729163), 300: (5.720968, 4.254584, 2.830852), 305: (1.043625, -1.464973, 5.662455),
    308: (2.153084, -4.276322, 4.038093), 312: (0.533422, -3.993222, 5.138202), 314: (0.699606, -5.291850, 5.448304),
    317: (0.583218, -4.517982, 5.339869), 321: (1.838624, -4.828746, 4.823737), 323: (7.542244, -1.049282, -2.431321),
    326: (0.597442, -2.013686, 5.866456), 334: (3.986562, 5.109487, 4.466315), 336: (1.395634, 5.011963, 5.316032),
    346: (5.258659, 0.945811, 2.974312), 348: (3.300681, 0.861641, 3.872784), 350: (1.820731, 1.467954, 4.224124),
    356: (7.743095, 2.364999, -2.005167), 358: (1.785794, -0.978284, 4.850470), 361: (7.270895, -2.890917, -2.252455),
    362: (1.856432, 2.585245, 3.757904), 365: (5.085276, -7.178590, 0.714711), 372: (6.407571, 2.236021, 1.560843),
    373: (3.670075, 2.360153, 3.635230), 376: (6.234883, -1.944430, 1.663542), 377: (1.292924, -9.295920, 4.094063),
    378: (3.210651, -8.533278, 2.802001), 380: (2.724032, 2.315802, 3.777151), 385: (2.724032, 2.961810, 3.871767),
    387: (3.670075, 2.927714, 3.724325), 397: (5.940524, -6.223629, -0.631468), 420: (1.246815, 0.230297, 5.681036),
    425: (3.832928, -1.537326, 4.137731), 454: (7.664182, 0.673132, -2.435867),
}

#: The mesh points MediaPipe's geometry pipeline fits the head's pose on (its
#: ``procrustes_landmark_basis``, same file): nose, eye corners, cheekbones,
#: temples and forehead, points an expression barely moves.
POSE_POINTS: tuple[int, ...] = (
    4, 6, 10, 33, 54, 67, 117, 119, 121, 127, 129, 132, 133, 136, 143, 147, 198, 205,
    263, 284, 297, 346, 348, 350, 356, 358, 361, 362, 365, 372, 376, 420, 425,
)

#: The iBUG points that no action unit moves (``ACTION_UNITS`` and the blink):
#: the nose, the eye corners and the upper jaw.
IBUG_POSE_POINTS: tuple[int, ...] = (0, 1, 2, 14, 15, 16, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 39, 42, 45)

#: Without an image the frame is taken to be the simulated webcam's.
DEFAULT_SIZE = (640, 480)

FIELDS = MODALITIES["head"].fields


def model_points(indices) -> np.ndarray:
    """The canonical face's points in the camera's axes (x right, y down, z
    away), centimetres: the face as it is with no rotation."""
    return np.array([CANONICAL_FACE[i] for i in indices], dtype=np.float64) * [1.0, -1.0, -1.0]


def ibug_model_points() -> np.ndarray:
    """(68, 3) canonical points of the iBUG 68, in the camera's axes (cm)."""
    from .tracker import IBUG_FROM_MESH

    return model_points(IBUG_FROM_MESH)


def camera_matrix(width: int, height: int) -> np.ndarray:
    """A webcam's intrinsics: focal length the image's width (a field of
    view of about 53 degrees across), the principal point its centre."""
    return np.array([[width, 0.0, width / 2.0], [0.0, width, height / 2.0], [0.0, 0.0, 1.0]])


def rotation(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> np.ndarray:
    """The head's rotation in the camera's frame: roll · pitch · yaw (``angles`` inverts it)."""
    cy, sy, cp, sp, cr, sr = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch), np.cos(roll), np.sin(roll)
    turn = np.array([[cy, 0.0, -sy], [0.0, 1.0, 0.0], [sy, 0.0, cy]])  # the nose (0, 0, -1) to (sin yaw, 0, -cos yaw)
    nod = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])  # the nose to (0, sin pitch, -cos pitch)
    tilt = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
    return tilt @ nod @ turn


def angles(r: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) of a rotation made by ``rotation``."""
    pitch = float(np.arcsin(np.clip(r[2, 1], -1.0, 1.0)))
    return float(np.arctan2(r[2, 0], r[2, 2])), pitch, float(np.arctan2(-r[0, 1], r[1, 1]))


def solve_pose(image_points: np.ndarray, model: np.ndarray, size=DEFAULT_SIZE):
    """``solvePnP`` of ``model`` (n, 3) onto ``image_points`` (n, 2):
    (rotation matrix, translation in cm) or ``None`` if it fails."""
    import cv2

    ok, rvec, tvec = cv2.solvePnP(model, np.ascontiguousarray(image_points, dtype=np.float64),
                                  camera_matrix(*size), None, flags=cv2.SOLVEPNP_SQPNP)
    if not ok or not np.all(np.isfinite(tvec)) or tvec[2, 0] <= 0:
        return None
    return cv2.Rodrigues(rvec)[0], tvec[:, 0]


def head_pose_from_ibug(points: np.ndarray, size=DEFAULT_SIZE) -> np.ndarray:
    """(yaw, pitch, roll, depth in cm) of a face's 68 iBUG points (pixels),
    fitted on the points no expression moves; all NaN if the fit fails."""
    keep = list(IBUG_POSE_POINTS)
    fit = solve_pose(np.asarray(points, dtype=np.float64)[keep, :2], ibug_model_points()[keep], size)
    if fit is None:
        return np.full(4, np.nan)
    r, t = fit
    return np.array([*angles(r), t[2]])


class HeadPoseReader:
    """The ``head`` modality's reader: ``reader(image, mesh)`` -> (yaw, pitch,
    roll, distance), all NaN without a face. ``distance`` is the log of the
    face's size (the inverse of its fitted depth) over the size of the first
    face since ``reset()``: 0 at the session's first face, + leaning in."""

    fields = FIELDS

    def __init__(self) -> None:
        self._model = model_points(POSE_POINTS)
        self._index = np.array(POSE_POINTS, dtype=np.intp)
        self._reference_depth: float | None = None

    def reset(self) -> None:
        self._reference_depth = None

    def __call__(self, image, mesh) -> np.ndarray:
        if mesh is None:
            return np.full(len(FIELDS), np.nan)
        size = DEFAULT_SIZE if image is None else (image.shape[1], image.shape[0])
        fit = solve_pose(np.asarray(mesh)[self._index, :2], self._model, size)
        if fit is None:
            return np.full(len(FIELDS), np.nan)
        r, t = fit
        if self._reference_depth is None:
            self._reference_depth = float(t[2])
        return np.array([*angles(r), np.log(self._reference_depth / t[2])])
