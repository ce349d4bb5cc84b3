"""The camera worker runs the body's readers (pose, hands) on some frames
only and holds their reading between (``tracker.BODY_PERIOD_S``): their
schedule, and what the held pose keeps of a real photo turning."""

from __future__ import annotations

import numpy as np

from facevalue.engine.sensor.modalities import MODALITIES
from facevalue.engine.sensor.tracker import BODY_PERIOD_S, Landmarker, TrackerConfig, _Held
from tests.engine.face_fixtures import FRAME_H, FRAME_W, astronaut_bgr, bundle, transforms_for  # noqa: F401 - a fixture
from tests.engine.sensor.bundle_fixtures import hands_bundle, pose_bundle  # noqa: F401 - fixtures

IMAGE = np.zeros((4, 4, 3), dtype=np.uint8)
MESH = np.zeros((478, 3))


class Counting:
    """A reader that says which call it is."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, image, mesh):
        self.calls += 1
        return np.array([float(self.calls), np.nan if mesh is None else 1.0])


def frames_run(held: _Held, times, meshes=None) -> list[int]:
    read, ran = Counting(), []
    for i, t in enumerate(times):
        before = read.calls
        out = held(read, IMAGE, MESH if meshes is None else meshes[i], t)
        assert out[0] == read.calls  # the last run's reading, held
        if read.calls > before:
            ran.append(i)
    return ran


def test_only_the_body_is_held():
    assert [name for name, m in MODALITIES.items() if m.held] == ["pose", "hands"]
    assert BODY_PERIOD_S == 0.1 and TrackerConfig().body_period_s == BODY_PERIOD_S


def test_at_30_fps_each_runs_one_frame_in_three_on_different_frames():
    times = [1000 + i / 30 for i in range(30)]
    assert frames_run(_Held(0.1), times) == list(range(0, 30, 3))
    assert frames_run(_Held(0.1, delay=0.05), times) == [0] + list(range(5, 30, 3))  # hands, half a period on
    jittered = [t + 0.004 * np.sin(7 * i) for i, t in enumerate(times)]  # a webcam's ±4 ms
    assert frames_run(_Held(0.1), jittered) == list(range(0, 30, 3))


def test_frames_a_step_apart_run_every_frame():
    """The pilots' simulated webcam gives a frame every 0.3 s: nothing held."""
    times = [i * 0.3 for i in range(10)]
    assert frames_run(_Held(0.1), times) == list(range(10))
    assert frames_run(_Held(0.1, delay=0.05), times) == list(range(10))


def test_a_face_coming_or_going_time_going_back_and_reset_read_again():
    times = [i / 30 for i in range(9)]
    meshes = [MESH, MESH, None, None, MESH, MESH, MESH, MESH, MESH]
    assert frames_run(_Held(0.1), times, meshes) == [0, 2, 4, 7]  # never a reading with a face on a frame without
    held, read = _Held(0.1), Counting()
    held(read, IMAGE, MESH, 5.0)
    held(read, IMAGE, MESH, 5.02)
    held(read, IMAGE, MESH, 1.0)  # a new scene, earlier on its clock
    assert read.calls == 2
    held.reset()
    held(read, IMAGE, MESH, 1.01)
    assert read.calls == 3
    assert np.isnan(held(lambda image, mesh: np.full(2, np.nan), None, MESH, 1.02)).all()  # no image: not held
    assert held(read, IMAGE, MESH, 1.03)[0] == 3.0  # and what was held before is still held


def test_the_held_pose_follows_a_turning_photo_as_the_every_frame_one_does(bundle, pose_bundle, hands_bundle):  # noqa: F811
    """The astronaut turning 30° over 60 frames at 30 fps (with a zoom and a
    shift): the held pose runs on a third of the frames, hands on another
    third, and its shoulder tilt follows the turn about as well as pose
    run on every frame (RMS error against the photo's own turn, after the
    first frame's offset: 0.077 held and 0.087 every frame, measured; it
    must stay within 1.3 times the every-frame error, or 0.05 rad)."""
    import cv2

    photo = astronaut_bgr()
    transforms = transforms_for(60)
    frames = [cv2.warpAffine(photo, m, (FRAME_W, FRAME_H), borderValue=(40, 40, 40)) for m in transforms]
    turn = np.array([np.arctan2(m[1, 0], m[0, 0]) for m in transforms])
    with Landmarker(modalities="face,pose,hands") as held, \
            Landmarker(TrackerConfig(body_period_s=0), modalities="face,pose,hands") as every:  # fmt: skip
        assert set(held.held) == {"pose", "hands"} and every.held == {}
        read = {"held": [], "every": []}
        for i, frame in enumerate(frames):
            for name, landmarker in (("held", held), ("every", every)):
                points, vectors = landmarker.sense(frame, i / 30)
                assert points is not None
                assert np.array_equal(vectors["hands"], [0.0, 3.0, 3.0])  # no hand in view, held or not
                read[name].append(vectors["pose"])
        assert held.held["pose"].runs == 20 and held.held["hands"].runs == 20
    error = {}
    for name, rows in read.items():
        tilt = np.array(rows)[:, 0]
        assert np.isfinite(tilt).all()
        error[name] = float(np.sqrt(np.mean((tilt - tilt[0] - (turn - turn[0])) ** 2)))
    assert error["held"] <= 1.3 * max(error["every"], 0.05), error
    held_rows = np.array(read["held"])
    assert all(np.array_equal(held_rows[i], held_rows[i - i % 3]) for i in range(60))  # held between its runs
