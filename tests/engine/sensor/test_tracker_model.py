"""--sensor tracker-model: the direct path's landmarks as the tracker would
report them, checked against the real tracker on rendered faces."""

from __future__ import annotations

import numpy as np

from facevalue.engine.bench.sensor import _session_poses
from facevalue.engine.sensor.simulated import SimulatedWebcam, camera_seed, renderer_for
from facevalue.engine.sensor.tracker import Landmarker
from facevalue.engine.sensor.tracker_model import ModelledWebcam, TrackerModel
from facevalue.engine.world.populations import make_user
from facevalue.engine.world.users.face import ACTION_UNITS, head_pose
from facevalue.engine.world.users.user import FacePose
from tests.engine.face_fixtures import bundle  # noqa: F401 - fixture


def test_each_unit_comes_back_as_the_tracker_returned_it():
    user = make_user("default", 0, 0)
    model = TrackerModel(lag=0.0)
    for name, unit in ACTION_UNITS.items():
        for size in (0.03, 0.06):
            seen = model.face(model.coefficients(user.neutral + size * unit, user.neutral), user.neutral)
            from facevalue.engine.sensor.tracker_fields import FIELDS

            assert np.allclose(seen - user.neutral, size * np.asarray(FIELDS[name])), name


def test_the_modelled_webcam_is_seeded_and_noisy_as_measured():
    user = make_user("default", 3, 0)
    poses = _session_poses(user, 40, 0)

    def run(seed):
        webcam = ModelledWebcam(np.random.SeedSequence(seed))
        out = []
        for pose in poses:
            user.pose = pose
            out.append(webcam(user))
        return np.array(out)

    a, b, c = run(1), run(1), run(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    spread = (a - c).std() / np.sqrt(2) / user.config.face_px  # the two runs differ by their noise alone
    assert 0.004 < spread < 0.02


def test_the_model_is_nearer_the_tracker_than_the_users_own_points_are(bundle):  # noqa: F811
    """Over a session's faces, the head held still (what neither path
    models well is how the tracker follows a moving head), each path's own
    mean taken out (the photo's shape is not the template's): what the
    tracker reads moves as the model says more than as the user's face
    does (0.38 against 0.48 px a point when measured)."""
    model = TrackerModel()
    gaps = {"model": [], "direct": []}
    with Landmarker() as landmarker:
        for index in (0, 1):
            user = make_user("default", index, 5)
            webcam = SimulatedWebcam(renderer_for(user, camera_seed("default", index, 5), index), landmarker)
            seen, modelled, direct, previous = [], [], [], None
            for pose in _session_poses(user, 60, 5):
                user.pose = pose = FacePose(pose.face, np.asarray(user.config.centre), 1.0, 0.0)
                seen.append(webcam(user))
                state = model.state(pose, user.neutral)
                modelled.append(model.points(state, previous, user.neutral, user.config.face_px))
                direct.append(head_pose(pose.face, pose.centre, user.config.face_px * pose.scale, pose.roll))
                previous = state
            seen, modelled, direct = (np.array(x) - np.mean(x, axis=0) for x in (seen, modelled, direct))
            gaps["model"].append(np.linalg.norm(seen - modelled, axis=2).mean())
            gaps["direct"].append(np.linalg.norm(seen - direct, axis=2).mean())
    assert np.mean(gaps["model"]) < 0.9 * np.mean(gaps["direct"]), gaps


def test_a_still_face_is_unchanged_by_the_model():
    user = make_user("default", 2, 0)
    model = TrackerModel()
    pose = FacePose(user.neutral, np.array([320.0, 240.0]), 1.0, 0.0)
    state = model.state(pose, user.neutral)
    assert np.allclose(model.points(state, state, user.neutral, 60.0), head_pose(user.neutral, (320, 240), 60.0, 0.0))
