import numpy as np
import pytest

from engine.features import (
    EXPRESSIVE_POINTS,
    ConcatFeatures,
    FaceFeatures,
    TaskFeatures,
    ValueFeatures,
    normalise,
)
from engine.landmarks import JAW, template_face


# a fixed irregularity, so that no point sits exactly on a tile boundary
# (where rounding alone decides between two tiles)
_SHAPE = template_face() + np.random.default_rng(0).normal(0, 0.004, (68, 2))


def face(scale=200.0, dx=100.0, dy=80.0):
    return _SHAPE * scale + [dx, dy]


def test_face_features_have_the_thesis_size():
    f = FaceFeatures()
    x = f(face())
    assert f.size == 9201 and f.bias == 9200
    assert x.size == 23 * 4 + 1 and x[-1] == 9200
    assert len(set(x.tolist())) == x.size and x.max() < f.size
    assert f.last_face_present


def test_expressive_points_are_23_and_skip_the_jaw():
    assert len(EXPRESSIVE_POINTS) == 23 == len(set(EXPRESSIVE_POINTS))
    assert not set(EXPRESSIVE_POINTS) & set(JAW)


def test_normalisation_removes_position_and_scale():
    f = FaceFeatures()
    assert (f(face()) == f(face(scale=350.0, dx=-40.0, dy=300.0))).all()
    n = normalise(face())
    assert np.allclose(n.mean(axis=0), 0) and np.isclose(n.std(), 1)


def test_an_expression_changes_some_tiles_but_not_all():
    f = FaceFeatures()
    neutral = face()
    smile = neutral.copy()
    smile[[48, 54], 1] -= 0.05 * 200 * 0.6  # mouth corners up ~0.05 of the face
    smile[[48, 54], 0] += [-6, 6]
    a, b = f(neutral), f(smile)
    changed = np.setdiff1d(a, b).size
    assert 0 < changed < a.size // 2


@pytest.mark.parametrize("frame", [None, np.full((68, 2), np.nan), np.full((68, 2), 5.0)])
def test_no_face_gives_the_bias_alone(frame):
    f = FaceFeatures()
    f(face())
    assert f(frame).tolist() == [9200]
    assert not f.last_face_present


def test_one_nan_landmark_is_no_face():
    bad = face()
    bad[30, 0] = np.nan
    assert FaceFeatures()(bad).tolist() == [9200]


@pytest.mark.parametrize("shape", [(67, 2), (68, 3), (136,), (478, 2)])
def test_wrong_landmark_shape_is_a_clear_error(shape):
    with pytest.raises(ValueError, match=r"expected \(68, 2\)"):
        FaceFeatures()(np.zeros(shape))


def test_task_features():
    t = TaskFeatures(grips=4, objects=3)
    assert t.size == 3 + 4 + 1
    assert t(2, 1).tolist() == [2, 4, 7]
    inf = TaskFeatures(grips=4, objects=None)
    assert inf(5, 0)[0] == 5 and inf(5 + 1024, 0)[0] == 5 and inf.size == 1024 + 5
    with pytest.raises(ValueError, match="grip 4 out of range"):
        t(0, 4)


def test_value_features_tile_the_critic_value():
    v = ValueFeatures(low=-2, high=0.5, tiles=10, tilings=8)
    assert v.size == 81 and v(-0.3).size == 9 and v(-0.3)[-1] == 80
    assert (v(-100.0) == v(-2.0)).all()
    assert np.intersect1d(v(-1.9), v(0.4)).tolist() == [80]
    with pytest.raises(ValueError, match="not finite"):
        v(np.nan)


def test_concat_offsets_each_part():
    t = TaskFeatures(grips=2, objects=2)
    c = ConcatFeatures(FaceFeatures(), t)
    x = c.combine(np.array([0, 9200]), t(1, 1))
    assert c.size == 9201 + 5 and x.tolist() == [0, 9200, 9201 + 1, 9201 + 3, 9201 + 4]
