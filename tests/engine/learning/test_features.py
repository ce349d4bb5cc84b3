import numpy as np
import pytest

from facevalue.engine.learning.features import (
    EXPRESSIVE_POINTS,
    ConcatFeatures,
    ExpressionBasis,
    FaceFeatureConfig,
    FaceFeatures,
    TaskFeatures,
    ValueFeatures,
    normalise,
)
from facevalue.engine.landmarks import JAW, template_face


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


def test_expression_basis_finds_a_planted_cue_under_noise():
    rng = np.random.default_rng(1)
    cue = np.zeros(136)
    cue[[96, 97, 108, 109]] = 0.5  # four coordinates moving together
    basis = ExpressionBasis(136, components=2, rate=0.002)
    assert basis(rng.normal(0, 0.1, 136)) is None  # nothing before its warm-up
    for _ in range(400):
        basis(rng.normal(0, 0.1, 136) + rng.choice([-1.0, 1.0]) * 0.3 * cue)
    assert abs(basis.vectors[:, 0] @ cue) > 0.95  # each coordinate alone has SNR 1.5; together 3
    pleased, annoyed = basis(0.3 * cue)[0], basis(-0.3 * cue)[0]
    assert abs(pleased - annoyed) > 1.5  # a cue is a couple of standard deviations


def test_expression_basis_keeps_its_signs_between_refits():
    rng = np.random.default_rng(2)
    cue = np.zeros(10)
    cue[:2] = 1 / np.sqrt(2)
    basis = ExpressionBasis(10, components=1, rate=0.01, warmup=10, every=5)
    signs = []
    for _ in range(300):
        basis(rng.normal(0, 0.05, 10) + rng.normal() * cue)
        if basis.vectors is not None:
            signs.append(np.sign(basis.vectors[:, 0] @ cue))
    assert len(set(signs[20:])) == 1  # once found, the direction never flips


def test_pca_face_features_size_and_warm_up():
    f = FaceFeatures(FaceFeatureConfig(tiling="pca", components=4, tiles=3, tilings=8, pca_warmup=5))
    assert f.size == 4 * 8 * 3 + 1
    rng = np.random.default_rng(0)
    frames = [face() + rng.normal(0, 0.5, (68, 2)) for _ in range(6)]
    assert [f(x).size for x in frames] == [1, 1, 1, 1, 33, 33]  # the bias alone until the basis exists
    assert f.last_face_present
    with pytest.raises(ValueError, match="components"):
        FaceFeatureConfig(tiling="pca", components=0)


def test_expression_basis_folds_frames_in_as_one_at_a_time_would():
    rng = np.random.default_rng(3)
    frames = rng.normal(0, 1, (57, 6))
    basis = ExpressionBasis(6, components=2, rate=0.05, warmup=10, every=7)
    mean, cov = np.zeros(6), np.zeros((6, 6))
    for n, x in enumerate(frames, start=1):
        basis(x)
        rate = max(1 / n, 0.05)
        d = x - mean
        mean += rate * d
        if n > 1:
            cov += rate * (np.outer(d, d) - cov)
    basis._fold()
    assert np.allclose(basis.cov, cov) and np.allclose(basis.mean, mean)


@pytest.mark.parametrize("changes, message", [
    ({"tiles": 0}, "tiles must be at least 1, got 0"),
    ({"tilings": 0}, "tilings must be at least 1, got 0"),
    ({"tiling": "pca", "pca_every": 0}, "pca_every must be at least 1, got 0"),
    ({"pca_warmup": -1}, "pca_warmup must be at least 1"),
    ({"smoothing": -1.0}, r"smoothing must be in \(0, 1\]"),
    ({"smoothing": 5.0}, r"smoothing must be in \(0, 1\]"),
    ({"smoothing": 0.0}, r"smoothing must be in \(0, 1\]"),  # the first frame forever
    ({"smoothing": float("nan")}, "smoothing"),
    ({"tiling": "pca", "pca_range": float("inf")}, "pca_range must be above 0 and finite"),
    ({"low": 2.0}, "low must be below high"),
    ({"high": float("nan")}, "low must be below high"),
    ({"points": (17, 68)}, "points must be landmark indices 0..67"),
    ({"points": ()}, "points must be landmark indices"),
    ({"tiling": "hex"}, "tiling must be 'points' or 'pca', got 'hex'"),
    ({"tiling": "linear"}, "tiling must be 'points' or 'pca'"),  # retired: docs/results/retired-options.md
])
def test_face_settings_that_would_break_or_mislead_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        FaceFeatureConfig(**changes)


def test_every_tiling_the_settings_accept_has_an_encoder():
    from facevalue.engine.learning.features.face_config import TILINGS

    for tiling in TILINGS:
        assert FaceFeatures(FaceFeatureConfig(tiling=tiling)).config.tiling == tiling


def test_face_settings_keep_their_meaningful_edges():
    FaceFeatureConfig(smoothing=1.0, tiles=1, tilings=1, pca_every=1)  # each frame, coarsest
    # low and high are the tile range only of points
    FaceFeatureConfig(tiling="pca", low=3.0)
