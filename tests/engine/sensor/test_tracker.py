"""The real MediaPipe model (the installed bundle: in CI the offline build)
on real photos, and on a video made from one, read through the camera."""

from __future__ import annotations

import json
import re
import os
import stat
import subprocess
import sys
import threading

import numpy as np
import pytest

from facevalue.engine.sensor.camera import CameraConfig
from facevalue.engine.landmarks import BROW_LEFT, BROW_RIGHT, EYE_LEFT, EYE_RIGHT, JAW, MOUTH_INNER, MOUTH_OUTER, NOSE_LOWER, interocular
from facevalue.engine.sensor.tracker import IBUG_FROM_MESH, FaceStatus, FaceTracker, Landmarker, TrackerConfig
from tests.engine.face_fixtures import FRAME_H, FRAME_W, astronaut_bgr, bundle, chelsea_bgr, face_video, transforms_for  # noqa: F401 - fixtures
from tests.engine.sensor.bundle_fixtures import attention_bundle  # noqa: F401 - a fixture

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def centre(points, group):
    return points[list(group)].mean(axis=0)


#: The astronaut's face box (x, y, w, h) from OpenCV's Haar cascade
#: (haarcascade_frontalface_default, OpenCV 5.1 contrib, scale 1.1, 5
#: neighbours): a detector independent of MediaPipe, so the box is not the
#: mesh checking itself. Fixed here because OpenCV 5's headless build no
#: longer ships the cascade classifier.
ASTRONAUT_FACE_BOX = (177, 66, 95, 95)


#: dlib's 68 points for the astronaut: dlib 20.0.1 (dlib-bin), its frontal
#: face detector (upsample 1) and the 68-point predictor from
#: face-recognition-models 0.3.0, run once outside this project. The mapped
#: MediaPipe points then lay 0.043 eye distances from these on average
#: (jaw 0.073, brows 0.054, eyes 0.035, lips 0.024-0.030; worst point 2 at 0.17).
DLIB_ASTRONAUT = np.array([
    (179, 104), (180, 116), (181, 127), (182, 139), (185, 150), (191, 160), (200, 168), (209, 176), (220, 178),
    (232, 177), (243, 171), (253, 163), (260, 154), (265, 143), (268, 131), (270, 120), (272, 108), (186, 94),
    (192, 88), (200, 87), (208, 89), (216, 92), (236, 93), (244, 91), (252, 91), (260, 92), (265, 99), (226, 102),
    (225, 111), (225, 119), (225, 127), (214, 131), (219, 133), (224, 134), (229, 133), (234, 132), (195, 101),
    (200, 98), (207, 98), (212, 104), (206, 104), (199, 104), (237, 106), (243, 100), (250, 100), (255, 105),
    (250, 107), (244, 107), (201, 139), (209, 139), (218, 139), (224, 141), (230, 140), (238, 140), (246, 141),
    (238, 151), (229, 155), (222, 156), (216, 155), (208, 150), (204, 141), (218, 143), (223, 144), (230, 143),
    (243, 142), (229, 150), (223, 151), (217, 150),
], dtype=float)  # fmt: skip


def check_face_geometry(points: np.ndarray, upright_tolerance_deg: float = 20.0) -> None:
    """The iBUG layout: eyes above the nose above the mouth, brows above eyes,
    image-left before image-right; checked in the face's own frame (turned so
    the eye line is level), after checking the face is within
    ``upright_tolerance_deg`` of upright."""
    assert points.shape == (68, 2) and np.isfinite(points).all()
    dx, dy = centre(points, EYE_RIGHT) - centre(points, EYE_LEFT)
    roll = np.arctan2(dy, dx)
    assert abs(np.degrees(roll)) < upright_tolerance_deg
    c, s = np.cos(-roll), np.sin(-roll)
    points = (points - points.mean(axis=0)) @ np.array([[c, -s], [s, c]]).T
    eyes_y = (centre(points, EYE_LEFT)[1] + centre(points, EYE_RIGHT)[1]) / 2
    assert centre(points, BROW_LEFT)[1] < centre(points, EYE_LEFT)[1]
    assert centre(points, BROW_RIGHT)[1] < centre(points, EYE_RIGHT)[1]
    assert eyes_y < points[30, 1] < centre(points, MOUTH_OUTER)[1] < points[8, 1]  # eyes, nose tip, mouth, chin
    assert centre(points, NOSE_LOWER)[1] < centre(points, MOUTH_OUTER)[1]
    # Left/right order (the image's left: the subject's right).
    assert points[0, 0] < points[8, 0] < points[16, 0]
    assert centre(points, EYE_LEFT)[0] < points[30, 0] < centre(points, EYE_RIGHT)[0]
    assert points[36, 0] < points[39, 0] < points[42, 0] < points[45, 0]  # eye corners
    assert points[17, 0] < points[21, 0] < points[22, 0] < points[26, 0]  # brow ends
    assert points[48, 0] < points[51, 0] < points[54, 0]  # mouth corners and top lip
    assert points[31, 0] < points[33, 0] < points[35, 0]  # nostrils
    # Contours run the way iBUG numbers them: left to right along the jaw,
    # the brows, the upper lids and lips; back along the lower ones; lids
    # and lips closed over their lower halves.
    x = points[:, 0]
    for run in (range(0, 17), range(17, 22), range(22, 27), range(36, 40), range(42, 46), range(48, 55), range(60, 65), range(31, 36)):
        assert np.all(np.diff(x[list(run)]) > 0), f"points {run.start}-{run.stop - 1} are not left to right"
    for run in ((39, 40, 41, 36), (45, 46, 47, 42), (54, 55, 56, 57, 58, 59, 48), (64, 65, 66, 67, 60)):
        assert np.all(np.diff(x[list(run)]) < 0), f"points {run} are not right to left"
    for upper, lower in ((37, 41), (38, 40), (43, 47), (44, 46), (50, 58), (51, 57), (52, 56), (61, 67), (62, 66), (63, 65)):
        assert points[upper, 1] < points[lower, 1], f"point {upper} is not above point {lower}"
    # The inner lip lies inside the outer lip.
    inner, outer = points[list(MOUTH_INNER)], points[list(MOUTH_OUTER)]
    assert outer[:, 0].min() <= inner[:, 0].min() and inner[:, 0].max() <= outer[:, 0].max()
    # The jaw runs down one side and up the other.
    jaw_y = points[list(JAW), 1]
    assert np.all(np.diff(jaw_y[:9]) > -2) and np.all(np.diff(jaw_y[8:]) < 2)


def test_mapping_table_is_68_distinct_mesh_points_without_iris():
    assert len(IBUG_FROM_MESH) == 68 and len(set(IBUG_FROM_MESH)) == 68
    assert max(IBUG_FROM_MESH) < 468  # 468-477 are placeholders in the offline build


def test_astronaut_has_a_face_in_ibug_layout(bundle):
    image = astronaut_bgr()
    with Landmarker(TrackerConfig(model_path=bundle.path)) as landmarker:
        points = landmarker.detect(image, 0.0)
    assert points is not None
    check_face_geometry(points)
    x, y, w, h = ASTRONAUT_FACE_BOX
    margin = 0.2 * w  # the Haar box stops above the chin and inside the jaw line
    assert (points[:, 0] > x - margin).all() and (points[:, 0] < x + w + margin).all()
    assert (points[:, 1] > y - margin).all() and (points[:, 1] < y + h + margin).all()
    # A plausible size: eye centres some 40 % of the face box apart.
    assert 0.25 * w < interocular(points) < 0.6 * w
    # Point for point, the mapping table agrees with dlib's predictor. Other
    # public tables' picks move single points by 0.1-0.25 eye distances
    # (162 for the jaw's first point: 0.24; 199 for the chin: 0.22).
    error = np.linalg.norm(points - DLIB_ASTRONAUT, axis=1) / interocular(DLIB_ASTRONAUT)
    assert error.mean() < 0.06 and error.max() < 0.2, (error.mean(), error.argmax(), error.max())


def test_cat_has_no_face(bundle):
    with Landmarker(TrackerConfig(model_path=bundle.path)) as landmarker:
        assert landmarker.detect(chelsea_bgr(), 0.0) is None
        # ...and a face found after it: no-face does not break the video stream.
        assert landmarker.detect(astronaut_bgr(), 0.04) is not None


@pytest.mark.parametrize("modalities", [("face",), ("face", "gaze")])  # the plain bundle and the attention one
def test_the_mesh_read_from_mediapipes_c_result_is_the_public_calls(bundle, attention_bundle, modalities):  # noqa: F811
    """The camera worker reads MediaPipe's C result as one array, where the
    public ``detect_for_video`` builds 478 Python objects a frame (0.9 ms):
    the same floats, bit for bit, on the moving astronaut and the cat."""
    import cv2

    photo = astronaut_bgr()
    frames = [cv2.warpAffine(photo, m, (FRAME_W, FRAME_H), borderValue=(40, 40, 40)) for m in transforms_for(30)]
    frames += [cv2.resize(chelsea_bgr(), (FRAME_W, FRAME_H))] * 2 + frames[:3]
    with Landmarker(modalities=modalities) as fast, Landmarker(modalities=modalities) as public:
        assert fast._read_mesh.fast  # the installed mediapipe has the binding it reads
        public._read_mesh.fast = False
        for i, frame in enumerate(frames):
            mesh, expected = fast.detect_mesh(frame, i / 30), public.detect_mesh(frame, i / 30)
            points, expected_points = fast.detect(frame, 10 + i / 30), public.detect(frame, 10 + i / 30)
            if 30 <= i < 32:  # the cat
                assert mesh is None and expected is None and points is None and expected_points is None
                continue
            assert mesh.shape == (478, 3) and np.array_equal(mesh, expected), i
            assert np.array_equal(points, expected_points), i


def test_rgb_input_matches_bgr_input(bundle):
    image = astronaut_bgr()
    with Landmarker(TrackerConfig(model_path=bundle.path)) as a, Landmarker(TrackerConfig(model_path=bundle.path)) as b:
        bgr = a.detect(image, 0.0)
        rgb = b.detect(np.ascontiguousarray(image[:, :, ::-1]), 0.0, bgr=False)
    np.testing.assert_allclose(bgr, rgb, atol=1e-6)


def test_timestamps_strictly_increase_even_for_equal_or_earlier_frames(bundle):
    image = astronaut_bgr()
    with Landmarker(TrackerConfig(model_path=bundle.path)) as landmarker:
        stamps = [landmarker.timestamp_ms(t) for t in (5.0, 5.0, 5.0004, 4.9, 5.1)]
        assert stamps == [0, 1, 2, 3, 100]
        # MediaPipe rejects a repeated timestamp in VIDEO mode; equal capture times must not reach it.
        for _ in range(3):
            assert landmarker.detect(image, 7.0) is not None


def test_bad_images_are_one_clear_error(bundle):
    with Landmarker(TrackerConfig(model_path=bundle.path)) as landmarker:
        with pytest.raises(ValueError, match=r"shape \(10, 10\).*H×W×3 uint8"):
            landmarker.detect(np.zeros((10, 10), np.uint8))
        with pytest.raises(ValueError, match="float64"):
            landmarker.detect(np.zeros((10, 10, 3)))
    with pytest.raises(RuntimeError, match="closed"):
        landmarker.detect(astronaut_bgr())


def test_closing_explicitly_leaves_a_clean_exit(bundle):
    code = (
        "import numpy as np, skimage.data\n"
        "from facevalue.engine.sensor.tracker import Landmarker, TrackerConfig\n"
        f"lm = Landmarker(TrackerConfig(model_path={bundle.path!r}))\n"
        "assert lm.detect(np.ascontiguousarray(skimage.data.astronaut()[:, :, ::-1]), 0.0) is not None\n"
        "lm.close()\n"
        "print('done')\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "done"
    assert "Exception" not in result.stderr and "Traceback" not in result.stderr
    # Creation's TFLite/glog chatter was kept off the terminal too.
    assert "XNNPACK" not in result.stderr and "W0000" not in result.stderr


def test_video_through_the_camera_thread(bundle, face_video):
    """Every frame of the moving astronaut is tracked where the transform put
    the face; the cat frames are no-face; then the file ends."""
    with Landmarker(TrackerConfig(model_path=bundle.path)) as landmarker:
        reference = landmarker.detect(astronaut_bgr(), 0.0)
    tracker = FaceTracker(TrackerConfig(model_path=bundle.path), CameraConfig(realtime=False, loop=False))
    tracker.open(face_video.path)
    faces = []
    try:
        while (face := tracker.read(timeout=10)).index >= 0:
            faces.append(face)
        assert face.status is FaceStatus.ENDED and not face.present and face.points is None
    finally:
        tracker.close()
    assert [f.index for f in faces] == list(range(len(face_video.transforms)))
    for face, m in zip(faces, face_video.transforms):
        assert face.detected_at >= face.captured_at
        if m is None:
            assert face.status is FaceStatus.NO_FACE and not face.present and face.points is None
            continue
        assert face.status is FaceStatus.TRACKING and face.present
        expected = reference @ m[:, :2].T + m[:, 2]
        scale = np.sqrt(abs(np.linalg.det(m[:, :2])))
        error = np.linalg.norm(face.points - expected, axis=1)
        # Within a tenth of the eye distance on average, a fifth at worst:
        # rotation, scale and MJPEG change the mesh a little, not its place.
        unit = interocular(reference) * scale
        assert error.mean() < 0.1 * unit and error.max() < 0.25 * unit, (error.mean() / unit, error.max() / unit)
        check_face_geometry(face.points, upright_tolerance_deg=25.0)
    times = [f.captured_at for f in faces]
    assert all(b > a for a, b in zip(times, times[1:]))


def test_tracker_reports_a_missing_camera_and_can_be_closed(bundle, capfd):
    tracker = FaceTracker(TrackerConfig(model_path=bundle.path), CameraConfig(backoff_s=0.05, backoff_max_s=0.1))
    tracker.open(96)
    try:
        statuses = {tracker.read(timeout=0.2).status for _ in range(10)}
    finally:
        tracker.close()
    assert FaceStatus.NO_CAMERA in statuses and statuses <= {FaceStatus.NO_CAMERA, FaceStatus.OPENING}
    assert capfd.readouterr().err == ""
    after = tracker.read()
    assert after.status is FaceStatus.ENDED and not after.present


def test_tracker_belongs_to_the_thread_that_reads(bundle, face_video):
    tracker = FaceTracker(TrackerConfig(model_path=bundle.path), CameraConfig(realtime=False, loop=True))
    tracker.open(face_video.path)
    errors = []
    try:
        assert tracker.read(timeout=10).present

        def other():
            try:
                tracker.read(timeout=10)
            except RuntimeError as error:
                errors.append(str(error))

        thread = threading.Thread(target=other)
        thread.start()
        thread.join()
    finally:
        tracker.close()
    assert len(errors) == 1 and "belongs to thread" in errors[0]


def run_cli(*args, env=None):
    return subprocess.run(
        [sys.executable, "-m", "facevalue.tui.cli", *args], capture_output=True, text=True, cwd=ROOT, timeout=300, env=env
    )


def test_landmarks_command_on_photos_and_video(bundle, face_video, tmp_path):
    import cv2

    face, cat = tmp_path / "astronaut.png", tmp_path / "chelsea.png"
    cv2.imwrite(str(face), astronaut_bgr())
    cv2.imwrite(str(cat), chelsea_bgr())
    drawn = tmp_path / "drawn.png"
    drawn.write_bytes(b"")
    drawn.chmod(0o644)  # even over a file others could read: a face is biometric data
    result = run_cli("landmarks", str(face), "--json", "--model", bundle.path, "--draw", str(drawn))
    assert result.returncode == 0, result.stderr
    assert stat.S_IMODE(drawn.stat().st_mode) == 0o600 and f"drew the points on {drawn}" in result.stderr
    out = json.loads(result.stdout)
    assert out["frames"][0]["present"] and len(out["frames"][0]["points"]) == 68
    check_face_geometry(np.array(out["frames"][0]["points"]))
    assert set(out["detect_ms"]) == {"median", "p95"}
    picture = cv2.imread(str(drawn))
    assert picture.shape == astronaut_bgr().shape and (picture != astronaut_bgr()).any()

    result = run_cli("landmarks", str(cat), "--json", "--model", bundle.path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["frames"] == [{"frame": 0, "present": False, "points": None, "detect_ms": pytest.approx(json.loads(result.stdout)["frames"][0]["detect_ms"])}]

    result = run_cli("landmarks", str(face_video.path), "--model", bundle.path)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == len(face_video.transforms) + 1
    assert lines[-1].startswith("30/32 frames with a face")

    result = run_cli("landmarks", str(tmp_path / "missing.png"))
    assert result.returncode == 2 and result.stdout == ""
    assert result.stderr.strip().splitlines() == [f"facevalue: '{tmp_path / 'missing.png'}' does not exist: expected an image or a video file"]
    (tmp_path / "empty").mkdir()
    (tmp_path / "broken.mp4").write_bytes(b"not a video")
    # what this command takes, not what --camera takes (an image folder too)
    for given, said in ((tmp_path / "empty", "is not a file: expected an image or a video file"),
                        (tmp_path / "broken.mp4", "OpenCV could not open it (expected an image or a video file)")):
        result = run_cli("landmarks", str(given))
        assert result.returncode == 2 and result.stderr.strip().endswith(said), result.stderr


def test_a_bundle_mediapipe_cannot_load_is_one_clear_error_at_open(tmp_path, face_video):
    import zipfile

    from facevalue.engine.sensor.models import ModelError

    junk = tmp_path / "junk.task"
    with zipfile.ZipFile(junk, "w") as z:  # a well-formed bundle of nonsense models
        for name in ("face_detector.tflite", "face_landmarks_detector.tflite"):
            z.writestr(name, b"junk" * 100)
    tracker = FaceTracker(TrackerConfig(model_path=str(junk)))
    with pytest.raises(ModelError, match=f"MediaPipe cannot load '{re.escape(str(junk))}': "):
        tracker.open(face_video.path)
    assert tracker.camera is None and tracker.read().status is FaceStatus.ENDED
