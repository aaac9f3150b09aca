"""The MAP-path refinement (``map_refine``): on noise-free keypoints of the tracker's own body
it removes a leg-angle bias of the MAP (in the image plane of a side view), keeps a correct
path where it is, stays at the MAP when held tightly to it, and only ever lowers its
objective; other likelihoods are not refined."""

from __future__ import annotations

import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.track.likelihood_keypoints import KeypointLikelihood
from problems.track.map_refine import refine_path, refined_path
from problems.track.pose_fit3d import N_PARAMS, PARAM_NAMES, joints_of
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions
from problems.track.render import default_camera, render_keypoints

FPS, T = 30.0, 15
DIMS = BodyDimensions.for_leg_length(0.9)
COL = {n: k for k, n in enumerate(PARAM_NAMES)}


def _walk_params() -> np.ndarray:
    """(T, N_PARAMS) a smooth walk of the tracker's body along world x (1.2 m/s)."""
    t = np.arange(T) / FPS
    p = np.zeros((T, N_PARAMS))
    p[:, COL["pelvis_x"]], p[:, COL["pelvis_z"]] = 1.2 * t, 0.87
    swing = 0.3 * np.sin(2 * np.pi * t / 1.1)
    p[:, COL["l_leg"]], p[:, COL["r_leg"]] = swing, -swing
    p[:, COL["l_knee"]], p[:, COL["r_knee"]] = 0.3 + 0.15 * np.sin(2 * np.pi * t / 1.1), 0.25
    return p


@pytest.fixture(scope="module")
def scene():
    truth = _walk_params()
    joints = joints_of(truth, DIMS)
    motion = Motion(fps=FPS, up=np.array([0.0, 0.0, 1.0]), source="test", names=JOINT_NAMES, positions=joints)
    camera = default_camera(motion)
    kp = render_keypoints(motion, camera, np.random.default_rng(0), noise_px=0.0, dropout=0.0)
    return truth, joints, KeypointLikelihood([(kp, camera)])


def _error_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean(np.linalg.norm(a - b, axis=-1)) * 1000)


def test_removes_a_leg_angle_bias_of_the_map(scene) -> None:
    truth, joints, likelihood = scene
    biased = truth.copy()
    biased[:, [COL["l_leg"], COL["r_leg"]]] += 0.15  # both thighs 8.6 deg forward
    biased[:, [COL["l_knee"], COL["r_knee"]]] -= 0.1
    start = _error_mm(joints_of(biased, DIMS), joints)
    out = refine_path(joints_of(biased, DIMS), likelihood, DIMS, FPS)
    assert start > 40.0
    assert _error_mm(out.joints, joints) < 5.0, (start, _error_mm(out.joints, joints))  # 87.6 -> 1.4 mm
    assert out.steps > 0 and all(np.diff(out.objective) < 0)


def test_a_correct_path_stays_and_a_tight_pull_keeps_the_map(scene) -> None:
    truth, joints, likelihood = scene
    kept = refine_path(joints, likelihood, DIMS, FPS, start=truth)
    assert _error_mm(kept.joints, joints) < 1.0
    biased = truth.copy()
    biased[:, COL["l_leg"]] += 0.15
    map_joints = joints_of(biased, DIMS)
    held = refine_path(map_joints, likelihood, DIMS, FPS, near_m=1e-4, start=biased)
    assert _error_mm(held.joints, map_joints) < 1.0


def test_only_keypoint_likelihoods_are_refined(scene) -> None:
    _, joints, likelihood = scene

    class Prior:
        joint_names, dims, fps = JOINT_NAMES, DIMS, FPS

    class Other:
        pass

    assert refined_path(Prior(), Other(), joints) is None
    assert refined_path(Prior(), likelihood, joints).shape == joints.shape
    with pytest.raises(ValueError):
        refine_path(joints[:, :5], likelihood, DIMS, FPS)
