"""The gaze, pose and hands readers (issue 25) on real models and real
photos: matplotlib's Grace Hopper and scikit-image's astronaut
(``render.photo``), and a blank frame with no face and no body.

Hands are not tested on a real hand: no package installed here ships an
image with one in view (searched: scikit-image's data, matplotlib's
sample_data, OpenCV's wheel, which has no samples, and every other image
file in the environment; the astronaut's hands are out of frame). The
hand bundle is tested loading and finding no hand on the photos and the
blank frame, and the reader's geometry on given points.
"""

from __future__ import annotations

import numpy as np
import pytest

from facevalue.engine.sensor import models
from facevalue.engine.sensor.body import FAR, NO_HAND, HandsReader, PoseReader, hands_fields, pose_fields
from facevalue.engine.sensor.gaze import EYES, GazeReader, has_real_irises, iris_offsets
from facevalue.engine.sensor.modalities import MODALITIES
from facevalue.engine.sensor.render import photo
from facevalue.engine.sensor.tracker import FaceTracker, Landmarker, TrackerConfig, bundles_for, mesh_to_ibug
from tests.engine.face_fixtures import bundle  # noqa: F401 - a fixture
from tests.engine.sensor.bundle_fixtures import attention_bundle, hands_bundle, pose_bundle  # noqa: F401 - fixtures

BLANK = np.zeros((480, 640, 3), dtype=np.uint8)


def _mesh(bundle_path: str, name: str) -> np.ndarray:
    image, _ = photo(name)
    with Landmarker(TrackerConfig(model_path=bundle_path)) as landmarker:
        mesh = landmarker.detect_mesh(image, 0.0)
    assert mesh is not None and mesh.shape == (478, 3), name
    return mesh


@pytest.mark.parametrize("name", ["grace_hopper", "astronaut"])
def test_the_attention_mesh_finds_real_irises_in_the_eyes(attention_bundle, name):  # noqa: F811
    import cv2

    mesh = _mesh(attention_bundle.path, name)
    assert has_real_irises(mesh)
    for (a, b), iris in EYES:
        width = np.linalg.norm(mesh[a, :2] - mesh[b, :2])
        contour = np.float32(mesh[list(models.ATTENTION_LEFT_EYE[:16] if a == 33 else models.ATTENTION_RIGHT_EYE[:16]), :2])
        hull = cv2.convexHull(contour)
        centre = mesh[iris, :2]
        # The centre inside the eye's opening; the edges round it at an iris's size.
        assert cv2.pointPolygonTest(hull, tuple(map(float, centre)), False) > 0, (name, iris)
        radii = np.linalg.norm(mesh[iris + 1:iris + 5, :2] - centre, axis=1) / width
        assert (0.12 < radii).all() and (radii < 0.35).all(), (name, radii)
        # The iris is darker than the eye's corners (the sclera and skin).
        gray = cv2.cvtColor(photo(name)[0], cv2.COLOR_BGR2GRAY).astype(float)
        at = lambda p: gray[int(round(p[1])), int(round(p[0]))]  # noqa: E731
        assert at(centre) < min(at(mesh[a]), at(mesh[b])), name
    gaze = GazeReader()(None, mesh)
    assert np.isfinite(gaze).all() and (np.abs(gaze) < 0.15).all(), gaze  # both look at the camera


def test_the_attention_mesh_keeps_the_plain_meshs_68_points(bundle, attention_bundle):  # noqa: F811
    plain, attention = _mesh(bundle.path, "astronaut"), _mesh(attention_bundle.path, "astronaut")
    a, b = mesh_to_ibug(plain)[:, :2], mesh_to_ibug(attention)[:, :2]
    iod = np.linalg.norm(a[36:42].mean(axis=0) - a[42:48].mean(axis=0))
    assert np.linalg.norm(a - b, axis=1).mean() < 0.05 * iod


def test_gaze_is_nan_on_the_plain_bundles_placeholder_irises(bundle):  # noqa: F811
    mesh = _mesh(bundle.path, "astronaut")
    assert not has_real_irises(mesh)
    assert np.isnan(GazeReader()(None, mesh)).all()
    assert np.isnan(GazeReader()(None, mesh[:468])).all()


def test_the_placeholder_check_is_np_allclose(bundle, attention_bundle):  # noqa: F811
    """``has_real_irises`` does ``np.allclose(irises, points 0-9, atol=1e-3)``'s
    test without its checks: the same answer on both bundles' meshes and on
    placeholders moved by less or more than its tolerance (1e-3 + 1e-5 · |x|)."""
    plain, attention = _mesh(bundle.path, "astronaut"), _mesh(attention_bundle.path, "astronaut")
    near, far = plain.copy(), plain.copy()
    near[470, 0] += 0.0009
    far[470, 0] += 0.01  # past atol + rtol · |x| (x in pixels: some 2e-3 here)
    for mesh in (plain, attention, near, far):
        assert has_real_irises(mesh) == (not np.allclose(mesh[468:478, :2], mesh[0:10, :2], atol=1e-3))
    assert [has_real_irises(m) for m in (plain, attention, near, far)] == [False, True, False, True]


def test_gaze_follows_the_iris_along_and_across_the_eye():
    mesh = np.zeros((478, 3))
    for (a, b), iris in EYES:  # level eyes 20 px wide, irises at their middles
        x0 = 100.0 if a == 33 else 200.0
        mesh[a, :2], mesh[b, :2] = (x0, 50.0), (x0 + 20.0, 50.0)
        mesh[iris:iris + 5, :2] = (x0 + 10.0, 50.0)
    mesh[:10, :2] = -1.0  # not the placeholders' copies
    assert np.allclose(GazeReader()(None, mesh), [0.0, 0.0])
    mesh[[468, 473], :2] += (2.0, 3.0)  # right and down by a tenth and 0.15 of an eye width
    assert np.allclose(GazeReader()(None, mesh), [0.1, 0.15])
    turned = mesh.copy()  # the whole face rolled 90° clockwise: the offset is the eye's, not the image's
    turned[:, :2] = np.stack([-mesh[:, 1], mesh[:, 0]], axis=1)
    assert np.allclose(iris_offsets(turned)[:, 1], iris_offsets(mesh)[:, 1])


def test_the_pose_model_finds_the_astronauts_shoulders(pose_bundle, attention_bundle):  # noqa: F811
    from mediapipe.tasks.python import BaseOptions, vision

    import mediapipe as mp
    from facevalue.engine.sensor.camera import quiet_stderr

    image, _ = photo("astronaut")
    mesh = _mesh(attention_bundle.path, "astronaut")
    options = vision.PoseLandmarkerOptions(base_options=BaseOptions(model_asset_path=pose_bundle.path),
                                           running_mode=vision.RunningMode.IMAGE)  # fmt: skip
    with quiet_stderr():
        landmarker = vision.PoseLandmarker.create_from_options(options)
    try:
        result = landmarker.detect(mp.Image(image_format=mp.ImageFormat.SRGB, data=np.ascontiguousarray(image[:, :, ::-1])))
    finally:
        landmarker.close()
    points = np.array([(p.x * 512, p.y * 512) for p in result.pose_landmarks[0]])
    left, right = sorted(points[[11, 12]], key=lambda p: p[0])
    face_left, face_right, chin = mesh[:468, 0].min(), mesh[:468, 0].max(), mesh[152, 1]
    # Below the chin, one either side of the face, a torso's width apart.
    assert chin < left[1] < chin + 150 and chin < right[1] < chin + 150, (left, right, chin)
    assert left[0] < face_left and right[0] > face_right, (left, right, face_left, face_right)
    assert 1.5 < (right[0] - left[0]) / (face_right - face_left) < 3.5
    # The nose on the mesh's nose tip, within a tenth of the face.
    assert np.linalg.norm(points[0] - mesh[1, :2]) < 0.1 * (face_right - face_left)

    reader = PoseReader()
    try:
        tilt, width, head_x, head_y = reader(image, None)
    finally:
        reader.close()
    assert abs(tilt) < 0.2 and 1.8 < width < 3.5 and abs(head_x) < 0.2 and -1.0 < head_y < -0.4


def test_pose_fields_are_the_documented_ratios():
    shoulders = np.array([[300.0, 200.0], [100.0, 200.0]])  # either order
    ears = np.array([[180.0, 100.0], [220.0, 100.0]])
    assert np.allclose(pose_fields(shoulders, ears), [0.0, 5.0, 0.0, -0.5])
    assert np.allclose(pose_fields(shoulders * 3, ears * 3), pose_fields(shoulders, ears))  # no image size in it
    tilted = np.array([[100.0, 200.0], [300.0, 220.0]])
    assert np.isclose(pose_fields(tilted, ears)[0], np.arctan2(20, 200))  # + when the image-right one is lower


def test_hands_find_none_on_the_photos(hands_bundle, attention_bundle):  # noqa: F811
    reader = HandsReader()
    try:
        for name in ("astronaut", "grace_hopper"):
            image, _ = photo(name)
            assert tuple(reader(image, _mesh(attention_bundle.path, name))) == NO_HAND
    finally:
        reader.close()


def test_hands_fields_are_the_documented_distances():
    mesh = np.zeros((478, 3))
    theta = np.linspace(0, 2 * np.pi, 468, endpoint=False)
    mesh[:468, :2] = np.stack([200 + 50 * np.cos(theta), 200 + 60 * np.sin(theta)], axis=1)  # a 100 px wide oval
    mesh[234, :2], mesh[454, :2] = (150, 200), (250, 200)
    mesh[152, :2] = (200, 260)
    mesh[13, :2], mesh[14, :2] = (200, 238), (200, 242)  # the mouth at (200, 240)
    at_mouth = np.tile([200.0, 240.0], (21, 1))
    assert np.allclose(hands_fields([at_mouth], mesh), [1.0, 0.0, 0.0])
    beside = np.tile([300.0, 200.0], (21, 1))  # 50 px right of the face's edge, above the chin
    raised, to_face, to_mouth = hands_fields([beside], mesh)
    assert raised == 1.0 and np.isclose(to_face, 0.5, atol=0.01) and np.isclose(to_mouth, np.hypot(100, 40) / 100)
    low = np.tile([200.0, 2000.0], (21, 1))
    assert np.allclose(hands_fields([low], mesh), [0.0, FAR, FAR])  # below the chin, cut at FAR
    assert np.allclose(hands_fields([low, at_mouth], mesh), [1.0, 0.0, 0.0])  # the nearer hand counts
    assert tuple(hands_fields([], mesh)) == NO_HAND


def test_every_reader_is_all_nan_on_a_blank_frame(pose_bundle, hands_bundle):  # noqa: F811
    readers = {"gaze": GazeReader(), "pose": PoseReader(), "hands": HandsReader()}
    try:
        for name, read in readers.items():
            n = len(MODALITIES[name].fields)
            for image, mesh in ((BLANK, None), (None, None)):
                out = read(image, mesh)
                assert out.dtype == np.float64 and out.shape == (n,) and np.isnan(out).all(), (name, out)
    finally:
        for read in readers.values():
            getattr(read, "close", lambda: None)()


def test_the_worker_loads_only_the_asked_modalities_bundles(attention_bundle, pose_bundle):  # noqa: F811
    assert bundles_for(("face",)) == ("face",)
    assert bundles_for(("face", "gaze")) == ("attention",)  # one face landmarker, with the irises
    assert bundles_for(("pose",)) == ("face", "pose")  # the 68 points come with every frame
    assert bundles_for(("face", "gaze", "pose", "hands")) == ("attention", "hands", "pose")
    image, _ = photo("grace_hopper")
    with Landmarker(modalities=("face", "gaze", "pose")) as landmarker:
        assert landmarker.model_path == attention_bundle.path and set(landmarker.readers) == {"gaze", "pose"}
        points, vectors = landmarker.sense(image, 0.0)
        assert points.shape == (68, 2) and set(vectors) == {"gaze", "pose"}
        assert all(np.isfinite(v).all() and v.shape == (len(MODALITIES[k].fields),) for k, v in vectors.items())
        points, vectors = landmarker.sense(BLANK, 1.0)
        assert points is None and all(np.isnan(v).all() for v in vectors.values())
    with Landmarker(modalities="face") as landmarker:
        assert landmarker.readers == {} and landmarker.sense(image, 0.0)[1] == {}


def test_the_tracker_gives_each_frame_its_modalities(attention_bundle, tmp_path):  # noqa: F811
    import cv2

    from facevalue.engine.sensor.camera import CameraConfig

    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "0.png"), photo("astronaut")[0])
    cv2.imwrite(str(folder / "1.png"), BLANK)
    tracker = FaceTracker(camera_config=CameraConfig(realtime=False, loop=False), modalities=("gaze",))
    tracker.open(folder)
    try:
        face = tracker.read(timeout=10)
        tracker.reset()  # a session's start: nothing to forget for gaze, and no error
        blank, end = tracker.read(timeout=10), tracker.read(timeout=10)
    finally:
        tracker.close()
    assert face.present and np.isfinite(face.modalities["gaze"]).all()
    assert not blank.present and np.isnan(blank.modalities["gaze"]).all()
    assert end.index == -1 and np.isnan(end.modalities["gaze"]).all()


def test_bad_modalities_are_one_clear_error():
    with pytest.raises(ValueError, match="unknown modality 'smell': expected some of face, head, gaze, motion, pose, hands"):
        Landmarker(modalities=("face", "smell"))
    with pytest.raises(ValueError, match="unknown modality 'smell'"):
        FaceTracker(modalities="face,smell")


def test_a_reader_that_cannot_be_imported_is_one_clear_error(monkeypatch):
    import dataclasses

    from facevalue.engine.sensor import modalities

    missing = dataclasses.replace(modalities.MODALITIES["motion"], reader="engine.sensor.no_such_reader:Reader")
    monkeypatch.setitem(modalities.MODALITIES, "motion", missing)
    with pytest.raises(ImportError, match=r"modality 'motion' needs its reader engine.sensor.no_such_reader:Reader, "
                                          r"which cannot be imported \(No module named"):
        Landmarker(modalities=("face", "motion"))
