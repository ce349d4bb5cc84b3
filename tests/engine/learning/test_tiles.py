import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from facevalue.engine.learning.tiles import TileCoder

finite = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    tiles=st.integers(1, 12),
    tilings=st.integers(1, 8),
    dims=st.integers(1, 3),
    x=arrays(np.float64, (5, 3), elements=finite),
)
def test_one_tile_per_tiling_in_range(tiles, tilings, dims, x):
    coder = TileCoder([tiles] * dims, tilings, [-1.0] * dims, [1.0] * dims)
    idx = coder.indices(x[:, :dims])
    assert idx.shape == (5, tilings)
    assert ((idx >= 0) & (idx < coder.size)).all()
    # tiling j's index lies in tiling j's block: exactly one per tiling
    block = idx // coder.tiles_per_tiling
    assert (block == np.arange(tilings)).all()


@settings(max_examples=200, deadline=None)
@given(x=arrays(np.float64, (2,), elements=st.floats(-0.9, 0.9)), eps=st.floats(-1e-3, 1e-3))
def test_nearby_inputs_share_tiles(x, eps):
    coder = TileCoder([10, 10], 4, [-1, -1], [1, 1])
    shared = np.intersect1d(coder.indices(x), coder.indices(x + eps))
    # a step of 1e-3 (tile width 0.2) can cross at most one boundary per axis per tiling
    assert shared.size >= 2


def test_far_inputs_share_no_tiles():
    coder = TileCoder([10, 10], 4, [-1, -1], [1, 1])
    assert np.intersect1d(coder.indices([-0.8, -0.8]), coder.indices([0.8, 0.8])).size == 0


@settings(max_examples=100, deadline=None)
@given(x=arrays(np.float64, (2,), elements=st.floats(-1e6, 1e6)))
def test_outside_range_is_clipped_onto_the_edge(x):
    coder = TileCoder([10, 10], 4, [-1, -1], [1, 1])
    assert (coder.indices(x) == coder.indices(np.clip(x, -1, 1))).all()


def test_tilings_resolve_finer_than_one_tiling():
    coder = TileCoder([10], 4, [0.0], [1.0])
    xs = np.linspace(0.0, 0.999, 400)[:, None]
    distinct = {tuple(row) for row in coder.indices(xs)}
    assert len(distinct) > 10 * 3  # one tiling alone gives 10


def test_per_point_ranges_broadcast():
    coder = TileCoder([10, 10], 4, [[0, 0], [10, 10]], [[1, 1], [11, 11]])
    a = coder.indices(np.array([[0.5, 0.5], [10.5, 10.5]]))
    assert (a[0] == a[1]).all()


def test_nan_and_bad_shapes_are_refused():
    coder = TileCoder([10, 10], 4, [-1, -1], [1, 1])
    with pytest.raises(ValueError, match="NaN"):
        coder.indices([np.nan, 0.0])
    with pytest.raises(ValueError, match="last axis must be 2"):
        coder.indices([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="greater"):
        TileCoder([10], 4, [1.0], [1.0])
