"""Stage interpolation: slerp of quaternions, observations onto a stage's frames, the stage
rates and the input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.smooth.resample import observations_at, resample_poses, slerp, stage_times
from problems.smooth.smoother import SmoothInputError, check_input, stage_rates


def test_slerp_halves_a_rotation():
    a = np.array([[1.0, 0, 0, 0]])
    b = np.array([[math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]])     # 90 deg about z
    mid = slerp(a, -b, np.array([0.5]))                                       # either hemisphere
    assert mid[0] == pytest.approx([math.cos(math.pi / 8), 0, 0, math.sin(math.pi / 8)])


def test_resample_poses_linear_and_spherical():
    q = np.array([[0.0, 1, 0, 0, 0], [1.0, math.cos(0.5), math.sin(0.5), 0, 0]])
    out = resample_poses(q, np.array([0.0, 1.0]), np.array([0.0, 0.25, 1.0]), (1,))
    assert out[1, 0] == pytest.approx(0.25)
    assert out[1, 1:] == pytest.approx([math.cos(0.125), math.sin(0.125), 0, 0])
    assert out[2] == pytest.approx(q[1])


def test_observations_land_on_the_nearest_stage_frame():
    y = np.arange(4.0)[:, None, None] * np.ones((4, 2, 3))
    w = np.ones((4, 2))
    t = stage_times(3 / 30, 120.0)
    assert len(t) == 13
    yy, ww = observations_at(y, w, 30.0, t)
    assert np.flatnonzero(ww[:, 0]).tolist() == [0, 4, 8, 12]
    assert yy[8, 1, 2] == 2.0


def test_stage_rates_double_up_to_the_output():
    assert stage_rates(30, 120) == [30, 60, 120]
    assert stage_rates(50, 120) == [50, 100, 120]
    assert stage_rates(240, 120) == [120]
    assert stage_rates(30, 120, staged=False) == [120]


def test_too_short_and_too_sparse():
    names = ("pelvis", "l_hip", "r_hip", "l_knee")
    with pytest.raises(SmoothInputError, match="too short"):
        check_input(Motion(30.0, (0, 0, 1), "", names, np.zeros((3, 4, 3))))
    p = np.full((40, 4, 3), np.nan)
    p[:5] = 0.0
    with pytest.raises(SmoothInputError, match="too sparse"):
        check_input(Motion(30.0, (0, 0, 1), "", names, p))
    p[:10] = 0.0
    check_input(Motion(30.0, (0, 0, 1), "", names, p))
