"""background.median_over_frames against numpy's median: bit for bit for odd and even K
(float32 and float64, ties and repeated values included), and its NaN policy."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.background import median_over_frames


@pytest.mark.parametrize("k", [1, 2, 3, 4, 7, 20])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_median_over_frames_equals_numpy(k, dtype):
    rng = np.random.default_rng(k)
    F = rng.normal(size=(k, 9, 11, 5)).astype(dtype)
    F[:, 0] = np.round(F[:, 0])  # ties: repeated values along the frame axis
    F[:, 1, 0] = 0.25  # every frame equal
    got = median_over_frames(F)
    want = np.median(F, axis=0)
    assert got.dtype == want.dtype and got.shape == want.shape
    np.testing.assert_array_equal(got, want)


def test_median_over_frames_refuses_non_finite():
    F = np.zeros((4, 3, 3, 5))
    F[2, 1, 1, 0] = np.nan
    assert np.isnan(np.median(F, axis=0)[1, 1, 0])  # numpy's policy: the NaN propagates
    with pytest.raises(ValueError, match="non-finite"):
        median_over_frames(F)
    F[2, 1, 1, 0] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        median_over_frames(F)
