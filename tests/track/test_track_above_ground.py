"""The one-sided ground term of ``problems/track/above_ground.py``: a body whose lowest sole point
is on or above the ground keeps the inner likelihood exactly; one whose toe is d under it loses
d^2 / (2 sigma^2); joints that are not soles (a knee under the ground) do not count; a scale that is not > 0 is refused."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.above_ground import AboveGround
from problems.track.priors.body_pose import JOINT_NAMES


class _Inner:
    n_frames = 3

    def log_likelihood(self, frame, joints, names, previous=None):
        return np.arange(len(joints), dtype=float)


def test_only_soles_under_the_ground_cost() -> None:
    joints = np.zeros((4, len(JOINT_NAMES), 3))
    joints[:, :, 2] = 0.5
    joints[1, JOINT_NAMES.index("r_toe"), 2] = 0.0  # on the ground
    joints[2, JOINT_NAMES.index("l_toe"), 2] = -0.04
    joints[3, JOINT_NAMES.index("l_knee"), 2] = -0.3  # not a sole point
    term = AboveGround(_Inner(), sigma_m=0.02)
    out = term.log_likelihood(0, joints, JOINT_NAMES)
    np.testing.assert_allclose(out, [0.0, 1.0, 2.0 - 0.5 * (0.04 / 0.02) ** 2, 3.0], atol=1e-12)
    assert term.n_frames == 3 and not hasattr(term, "residuals")
    for bad in (0.0, -0.02, float("nan")):
        with pytest.raises(ValueError):
            AboveGround(_Inner(), sigma_m=bad)
