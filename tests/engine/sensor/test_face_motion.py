"""Face motion (issue 25's ``motion`` modality): optical flow in regions
anchored on MediaPipe's mesh, read from the real photos rendered with real
cues, through the real model (the installed bundle: in CI the offline build)."""

from __future__ import annotations

import numpy as np
import pytest

from facevalue.engine.sensor.face_motion import ANCHORS, FIELDS, FaceMotionReader, motion_fields
from facevalue.engine.sensor.simulated import camera_seed, render_pose, renderer_for
from facevalue.engine.sensor.tracker import Landmarker
from facevalue.engine.world.populations import make_user
from facevalue.engine.world.users.face import ACTION_UNITS
from facevalue.engine.world.users.user import FacePose
from tests.engine.face_fixtures import bundle  # noqa: F401 - fixture


@pytest.fixture(scope="module")
def landmarker(bundle):  # noqa: F811
    with Landmarker() as landmarker:
        yield landmarker


def show(landmarker, index: int, unit: str, amplitude: float = 0.06):
    """User ``index``'s webcam: 3 neutral frames, then 2 of ``unit``; the
    flow reader's fields for each, the rendered motion (the reader's fields
    of what the warp moved the anchors by) and the meshes."""
    user = make_user("default", index, 0)
    renderer = renderer_for(user, camera_seed("default", index, 0), index)
    centre = np.asarray(user.config.centre, dtype=float)
    face = user.neutral + amplitude * ACTION_UNITS[unit]
    reader = FaceMotionReader()
    media_time = (landmarker.last_time or 0.0) + 10.0
    landmarker.detect(np.zeros_like(renderer.base), media_time)  # a fresh scene
    read, meshes = [], []
    for f in [user.neutral] * 3 + [face] * 2:
        media_time += 0.3
        image = render_pose(renderer, FacePose(f, centre, 1.0, 0.0))
        meshes.append(landmarker.detect_mesh(image, media_time))
        read.append(reader(image, meshes[-1]))
    true = motion_fields(renderer.pixel_motion(user.neutral, face, meshes[2][list(ANCHORS), :2]), meshes[2])
    return np.array(read), true


def field(name: str) -> int:
    return FIELDS.index(name)


@pytest.mark.parametrize("index", [0, 1])  # one user a photo
def test_flow_in_the_brow_region_rises_when_the_brows_lower(landmarker, index):
    """A brow lowering (0.06 IOD, a full cue): the brows' flow is down (dy >
    0) and inwards, the glabella's sides drawn together, on the frame it
    comes on in; its share of the rendered motion at least 0.5 (bench
    sensor's channels.motion.brow_lower: 0.85 over 8 users; MediaPipe's
    points keep 0.09-0.16)."""
    read, true = show(landmarker, index, "brow_lower")
    onset = read[3]
    assert onset[field("brows_dy")] > 0 and true[field("brows_dy")] > 0
    assert onset[field("brows_dx")] < 0 and onset[field("glabella_dx")] < 0
    assert onset @ true / (true @ true) >= 0.5, (onset, true)
    assert np.abs(read[4]).max() < 0.2 * np.abs(true).max()  # held: nothing moves any more


@pytest.mark.parametrize("index", [0, 1])
def test_a_lip_press_closes_the_lips(landmarker, index):
    """Lips pressed together: the lips' flow closes them, at least 0.5 of
    the rendered motion (issue 25's target; bench: 0.68 over 8 users,
    MediaPipe's points 0.24-0.30)."""
    read, true = show(landmarker, index, "lip_press")
    assert read[3][field("lips_dy")] > 0 and true[field("lips_dy")] > 0
    assert read[3] @ true / (true @ true) >= 0.5, (read[3], true)


def test_a_still_face_reads_zeros_first_and_almost_nothing_after(landmarker):
    read, _ = show(landmarker, 0, "smile")
    assert np.array_equal(read[0], np.zeros(len(FIELDS)))  # nothing to move from yet
    assert np.abs(read[1:3]).max() < 0.01  # IOD a frame: the webcam's noise only


def test_no_face_reads_all_nan_and_the_next_face_starts_again(landmarker):
    user = make_user("default", 0, 0)
    renderer = renderer_for(user, camera_seed("default", 0, 0), 0)
    image = render_pose(renderer, FacePose(user.neutral, np.asarray(user.config.centre, dtype=float), 1.0, 0.0))
    mesh = landmarker.detect_mesh(image, (landmarker.last_time or 0.0) + 10.0)
    blank = np.zeros_like(image)
    assert landmarker.detect_mesh(blank, landmarker.last_time + 10.0) is None
    reader = FaceMotionReader()
    assert np.array_equal(reader(image, mesh), np.zeros(len(FIELDS)))
    for got in (reader(blank, None), reader(None, None)):
        assert got.shape == (10,) and got.dtype == np.float64 and np.isnan(got).all()
    assert np.array_equal(reader(image, mesh), np.zeros(len(FIELDS)))  # after the gap: a first frame again
    reader.reset()
    assert np.array_equal(reader(image, mesh), np.zeros(len(FIELDS)))
    with pytest.raises(ValueError, match="unknown flow method"):
        FaceMotionReader(method="farneback")


def _reference_fields(moved: np.ndarray, mesh: np.ndarray) -> np.ndarray:
    """``motion_fields`` as first written (each region's sides averaged, then
    combined one by one): the reader's vectorised fields must equal it."""
    from facevalue.engine.sensor.face_motion import REGIONS
    from facevalue.engine.sensor.tracker import IBUG_FROM_MESH

    left, right = mesh[list(IBUG_FROM_MESH[36:42]), :2].mean(axis=0), mesh[list(IBUG_FROM_MESH[42:48]), :2].mean(axis=0)
    iod = float(np.linalg.norm(right - left))
    c, s = (right - left) / iod
    moved = moved @ np.array([[c, s], [-s, c]]).T / iod
    out, k = [], 0
    for name, (first, second) in REGIONS.items():
        a, b = moved[k:k + len(first)].mean(axis=0), moved[k + len(first):k + len(first) + len(second)].mean(axis=0)
        k += len(first) + len(second)
        out += [(a[0] + b[0]) / 2, (a[1] - b[1]) / 2] if name == "lips" else [(b[0] - a[0]) / 2, (a[1] + b[1]) / 2]
    return np.array(out)


def _reference_reader():
    """The reader's Lucas-Kanade path as first written (every step spelled
    out with numpy's own calls), to hold the faster one to its readings."""
    import cv2

    from facevalue.engine.sensor.face_motion import METHODS, RIGID

    crop_iod, window_iod = METHODS["lk"]
    anchors, n = np.array(ANCHORS + RIGID), len(ANCHORS)
    previous = None

    def read(image, mesh):
        nonlocal previous
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        before, previous = previous, grey
        if before is None:
            return np.zeros(len(FIELDS))
        left, right = mesh[[33, 160, 158, 133, 153, 144], :2].mean(axis=0), mesh[[362, 385, 387, 263, 373, 380], :2].mean(axis=0)
        iod = float(np.linalg.norm(right - left))
        points, margin, (h, w) = mesh[anchors, :2], 0.3 * iod, grey.shape
        x0, y0 = np.clip(np.floor(points.min(axis=0) - margin), 0, [w - 1, h - 1]).astype(int)
        x1, y1 = np.clip(np.ceil(points.max(axis=0) + margin), [x0 + 2, y0 + 2], [w, h]).astype(int)
        scale = crop_iod / iod
        size = (max(8, int(round((x1 - x0) * scale))), max(8, int(round((y1 - y0) * scale))))
        a = cv2.resize(before[y0:y1, x0:x1], size, interpolation=cv2.INTER_AREA)
        b = cv2.resize(grey[y0:y1, x0:x1], size, interpolation=cv2.INTER_AREA)
        sx, sy = size[0] / (x1 - x0), size[1] / (y1 - y0)
        at = np.column_stack([(points[:, 0] - x0) * sx, (points[:, 1] - y0) * sy])
        half = max(1, int(round(window_iod * crop_iod)))
        found, status, _ = cv2.calcOpticalFlowPyrLK(a, b, at.astype(np.float32), None, winSize=(2 * half + 1,) * 2, maxLevel=2)
        moved = found.astype(np.float64) - at
        moved[status[:, 0] == 0] = 0.0
        head, _ = cv2.estimateAffinePartial2D(at[n:], at[n:] + moved[n:], method=cv2.LMEDS)
        if head is not None:
            moved = moved - (at @ head[:, :2].T + head[:, 2] - at)
        return _reference_fields(moved[:n] / np.array([sx, sy]), mesh)

    return read


def test_the_readers_fields_are_the_reference_computations(landmarker):
    """The reader computes its crop, its anchors and its ten fields with
    precomputed indices and one matrix (0.15 ms a frame less than the loops
    it replaced): on a nodding, smiling user's rendered frames through the
    real model, and on the moving astronaut, its fields are the reference's
    within 1e-12 IOD (they differ in the last bits of the sums' order)."""
    import cv2

    from tests.engine.face_fixtures import FRAME_H, FRAME_W, astronaut_bgr, transforms_for

    user = make_user("default", 1, 0)
    renderer = renderer_for(user, camera_seed("default", 1, 0), 1)
    centre = np.asarray(user.config.centre, dtype=float)
    smile = user.neutral + 0.06 * ACTION_UNITS["smile"]
    frames = [render_pose(renderer, FacePose(f, centre, 1.0, 0.0, pitch=p))
              for f, p in [(user.neutral, 0.0)] * 2 + [(smile, 0.0), (smile, 0.05), (user.neutral, 0.1), (user.neutral, 0.0)]]
    photo = astronaut_bgr()
    frames += [cv2.warpAffine(photo, m, (FRAME_W, FRAME_H), borderValue=(40, 40, 40)) for m in transforms_for(30)[::3]]
    reader, reference = FaceMotionReader(), _reference_reader()
    rng = np.random.default_rng(0)
    media_time = (landmarker.last_time or 0.0) + 10.0
    read = 0
    for i, image in enumerate(frames):
        media_time += 0.3
        mesh = landmarker.detect_mesh(image, media_time)
        if i == 6:  # the astronaut starts: a new scene, as after reset()
            reader.reset()
            reference = _reference_reader()
        got, expected = reader(image, mesh), reference(image, mesh)
        assert np.allclose(got, expected, rtol=0, atol=1e-12), (i, got - expected)
        read += bool(np.abs(expected).max() > 0.005)
        moved = rng.normal(size=(len(ANCHORS), 2))
        assert np.allclose(motion_fields(moved, mesh), _reference_fields(moved, mesh), rtol=0, atol=1e-12)
    assert read >= 8  # most frames moved: the comparison is not of zeros
