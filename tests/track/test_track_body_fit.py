"""The segment lengths fitted to keypoints (``problems.track.body_fit.fit_lengths``).

Noise-free keypoints of the tracker's own body with lengths off de Leva's fractions (thigh
+6 %, shank -6 %, neck +8 %), seen by the evaluation's side-view camera in five walking
poses with a sole on the ground and the out-of-plane DOFs at 0: started from the de Leva
lengths, the fit recovers the thigh, shank and neck within 1 cm (they start 2.4, 2.4 and 3.9 cm off; the
weak pull of each length towards its start, sd 15 % in log, is what is left). Slow (~6 s).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from problems.track.body_fit import fit_lengths
from problems.track.pose_fit3d import N_PARAMS, joints_of
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions
from problems.track.render import default_camera


@pytest.mark.slow
def test_fit_lengths_recovers_the_body() -> None:
    from problems.mocap.motion_file import read_motion
    from problems.track.synthetic_clips import CLIPS

    camera = default_camera(read_motion(CLIPS["walk"]))
    start = BodyDimensions.for_leg_length(0.86)
    truth = dataclasses.replace(start, thigh=1.06 * start.thigh, shank=0.94 * start.shank,
                                neck_height=1.08 * start.neck_height)
    params = np.zeros((5, N_PARAMS))
    swing = np.linspace(-0.4, 0.4, 5)
    params[:, 0] = np.linspace(-0.6, 0.6, 5)  # pelvis x (m): walking along the camera's view
    params[:, 6], params[:, 7] = swing, -swing  # thighs
    params[:, 12], params[:, 13] = 0.2 + 0.3 * (swing > 0), 0.2 + 0.3 * (swing < 0)  # knees
    params[:, 4] = 0.05  # torso lean (rad); the out-of-plane DOFs stay 0, as the fit's weak prior assumes
    soles = [JOINT_NAMES.index(n) for n in JOINT_NAMES if n[2:] in ("heel", "mtp", "toe")]
    params[:, 2] = 1.0
    params[:, 2] -= joints_of(params, truth)[:, soles, 2].min(axis=1)  # a sole on z = 0
    pixels = camera.project(joints_of(params, truth))
    scores = np.ones(pixels.shape[:2])
    guess = params[0].copy()
    guess[6:] = 0.0
    fitted, _ = fit_lengths(pixels, scores, JOINT_NAMES, camera, start, guess, range(5), rounds=3)
    for name in ("thigh", "shank", "neck_height"):
        assert abs(getattr(start, name) - getattr(truth, name)) > 0.02
        assert abs(getattr(fitted, name) - getattr(truth, name)) < 0.01, (name, getattr(fitted, name),
                                                                          getattr(truth, name))
