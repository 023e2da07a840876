"""The pieces of compositing into the talker's video (core.synthesis.composite): the backdrop
played forward then backward, and the feathered blend's alpha."""
from __future__ import annotations

import numpy as np
import pytest

from core.synthesis import feather_alpha, pingpong_index


def test_a_short_backdrop_plays_forward_then_backward_without_a_jump():
    assert pingpong_index(4, 10).tolist() == [0, 1, 2, 3, 2, 1, 0, 1, 2, 3]
    assert pingpong_index(1, 3).tolist() == [0, 0, 0]
    idx = pingpong_index(75, 300)
    assert idx.min() == 0 and idx.max() == 74 and np.abs(np.diff(idx)).max() == 1
    with pytest.raises(ValueError):
        pingpong_index(0, 5)


def test_the_feathered_alpha_is_zero_at_the_edge_and_one_inside():
    mask = np.zeros((100, 100), bool)
    mask[20:80, 20:80] = True
    a = feather_alpha(mask, 3.0)
    assert a.dtype == np.float32 and a.shape == mask.shape
    assert a[~mask].max() == 0.0                    # nothing leaks outside the face
    assert a[20, 50] < 0.05 and a[21, 50] < 0.1    # the warp's outermost rows are left out
    assert a[50, 50] == pytest.approx(1.0, abs=1e-3)
    assert np.all(np.diff(a[20:50, 50]) >= -1e-6)  # rises monotonically inwards
    np.testing.assert_array_equal(feather_alpha(mask, 0.0), mask.astype(np.float32))
