"""The camera worker runs the body's readers (pose, hands) on some frames
only and holds their reading between (``tracker.BODY_PERIOD_S``): their
schedule, and what the held pose keeps of a real photo turning."""

from __future__ import annotations

import numpy as np

from facevalue.engine.sensor.modalities import MODALITIES
from facevalue.engine.sensor.tracker import BODY_PERIOD_S, Landmarker, TrackerConfig, _Held, held_to_run
from tests.engine.face_fixtures import FRAME_H, FRAME_W, astronaut_bgr, bundle, transforms_for  # noqa: F401 - a fixture
from tests.engine.sensor.bundle_fixtures import hands_bundle, pose_bundle  # noqa: F401 - fixtures

IMAGE = np.zeros((4, 4, 3), dtype=np.uint8)
MESH = np.zeros((478, 3))


def schedule(times, names=("pose", "hands"), faces=None) -> dict[str, list[int]]:
    """The frames each held reader runs on, fed frames at ``times`` (with a
    face, or as ``faces`` says), as ``Landmarker.sense`` feeds them; checks
    that every frame gives the last run's reading."""
    held = {name: _Held(0.1) for name in names}
    calls = {name: 0 for name in names}
    ran = {name: [] for name in names}
    for i, t in enumerate(times):
        face = True if faces is None else faces[i]
        run = held_to_run(held, face, t)
        for name, h in held.items():
            if name in run:
                calls[name] += 1
                out = h.run(lambda image, mesh: np.array([float(calls[name])]), IMAGE, MESH if face else None, t)
                ran[name].append(i)
            else:
                out = h.held()
            assert out[0] == calls[name] and h.runs == calls[name]
    return ran


def test_only_the_body_is_held():
    assert [name for name, m in MODALITIES.items() if m.held] == ["pose", "hands"]
    assert BODY_PERIOD_S == 0.1 and TrackerConfig().body_period_s == BODY_PERIOD_S


def test_at_30_fps_each_runs_one_frame_in_three_on_different_frames():
    times = [1000 + i / 30 for i in range(30)]
    ran = schedule(times)
    assert ran["pose"] == list(range(0, 30, 3))
    assert ran["hands"] == [0] + list(range(4, 30, 3))  # both on the first frame, then a frame after pose
    jittered = [t + 0.004 * np.sin(7 * i) for i, t in enumerate(times)]  # a webcam's ±4 ms
    assert schedule(jittered) == ran
    assert schedule(times, names=("pose",))["pose"] == list(range(0, 30, 3))
    slower = schedule([i / 15 for i in range(12)])  # 15 fps: each every other frame, in turn
    assert slower == {"pose": [0, 2, 4, 6, 8, 10], "hands": [0, 3, 5, 7, 9, 11]}


def test_they_come_apart_again_after_a_face_returns_together():
    """A face coming back makes both read at once (nothing held fits the
    frame); a frame later they take turns again."""
    times = [i / 30 for i in range(20)]
    faces = [True] * 5 + [False] * 3 + [True] * 12
    ran = schedule(times, faces=faces)
    assert ran["pose"] == [0, 3, 5, 8, 11, 14, 17]  # the face gone (5), back (8): both read
    assert ran["hands"] == [0, 4, 5, 8, 12, 15, 18]  # then a frame after pose again


def test_frames_a_step_apart_run_every_frame():
    """The pilots' simulated webcam gives a frame every 0.3 s: nothing held."""
    assert schedule([i * 0.3 for i in range(10)]) == {"pose": list(range(10)), "hands": list(range(10))}
    assert schedule([i * 0.2 for i in range(10)]) == {"pose": list(range(10)), "hands": list(range(10))}


def test_time_going_back_and_reset_read_again():
    held = {"pose": _Held(0.1)}
    read = lambda image, mesh: np.zeros(1)  # noqa: E731
    assert held_to_run(held, True, 5.0) == ["pose"]
    held["pose"].run(read, IMAGE, MESH, 5.0)
    assert held_to_run(held, True, 5.02) == []
    assert held_to_run(held, True, 1.0) == ["pose"]  # a new scene, earlier on its clock
    assert held_to_run(held, False, 5.02) == ["pose"]  # no face where the reading had one
    held["pose"].reset()
    assert held_to_run(held, True, 5.02) == ["pose"]


def test_the_held_pose_follows_a_turning_photo_as_the_every_frame_one_does(bundle, pose_bundle, hands_bundle):  # noqa: F811
    """The astronaut turning 30° over 60 frames at 30 fps (with a zoom and a
    shift): the held pose runs on a third of the frames, hands on another
    third (the first frame is both's), and its shoulder tilt follows the turn about as well as pose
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
        assert held.held["pose"].runs == 20 and held.held["hands"].runs == 20  # hands: 0, then 4, 7, ..., 58
    error = {}
    for name, rows in read.items():
        tilt = np.array(rows)[:, 0]
        assert np.isfinite(tilt).all()
        error[name] = float(np.sqrt(np.mean((tilt - tilt[0] - (turn - turn[0])) ** 2)))
    assert error["held"] <= 1.3 * max(error["every"], 0.05), error
    held_rows = np.array(read["held"])
    assert all(np.array_equal(held_rows[i], held_rows[i - i % 3]) for i in range(60))  # held between its runs
