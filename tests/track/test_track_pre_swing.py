"""``WalkerPrior.pre_swing_s``: for that long after a heel strike both knees take the stance-knee
row (Table 3.1: sigma 50 rad/s^2, the swing knee's 300), then the trailing knee the swing row with
its rest 5 psi_hip; 0 leaves Table 3.1's roles. The tracker's AW takes 0.1 s on keypoints, 0 on
video (``pipeline.TRACKING_PRE_SWING_S``); the evaluation CLI refuses values outside [0, 0.5] s
with exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.pipeline import TRACKING_PRE_SWING_S, make_prior
from problems.track.priors.dofs3d import SWING_KNEE_REST_GAIN
from problems.track.priors.state import DOF


def test_the_trailing_knee_keeps_the_stance_row_until_the_pre_swing_ends() -> None:
    assert dict(TRACKING_PRE_SWING_S) == {"video": 0.0, "keypoints": 0.1}
    assert make_prior("anthropomorphic", 30.0, 1.62, likelihood="video")[0].pre_swing_s == 0.0
    prior, _ = make_prior("anthropomorphic", 30.0, 1.62)
    assert prior.pre_swing_s == 0.1
    prior.pre_swing_s = 0.0
    stance, swing = prior.rows["stance_knee"], prior.rows["swing_knee"]
    n = 4
    x = np.zeros((n, max(prior.leg_indices) + 1))  # dof_arrays reads the two leg angles only
    x[:, prior.leg_indices[0]], x[:, prior.leg_indices[1]] = 0.3, -0.3  # just after a strike: psi_hip 0.6
    stance_left = np.array([True, True, False, False])
    since = np.array([0.02, 0.2, 0.02, 0.2])
    default = prior.dof_arrays(x, stance_left, since)
    prior.pre_swing_s = 0.1
    arrays = prior.dof_arrays(x, stance_left, since)
    l, r = DOF["l_knee"], DOF["r_knee"]
    trailing = np.array([r, r, l, l])
    rows = np.arange(n)
    for key in ("sigma", "k"):
        np.testing.assert_array_equal(default[key][rows, trailing], getattr(swing, key))
        np.testing.assert_array_equal(arrays[key][rows, trailing], [getattr(stance, key), getattr(swing, key)] * 2)
    np.testing.assert_allclose(arrays["rest"][rows, trailing], [stance.rest, SWING_KNEE_REST_GAIN * 0.6] * 2)
    np.testing.assert_array_equal(arrays["sigma"][rows, np.where(stance_left, l, r)], stance.sigma)  # stance knee
    np.testing.assert_array_equal(prior.dof_arrays(x, stance_left)["sigma"], default["sigma"])  # no times: roles


def test_the_evaluation_refuses_a_pre_swing_out_of_range(tmp_path, capsys) -> None:
    from problems.track.evaluation import main

    with pytest.raises(SystemExit) as e:
        main(["--out", str(tmp_path / "out"), "--pre-swing", "0.6"])
    assert e.value.code == 2 and not (tmp_path / "out").exists()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
