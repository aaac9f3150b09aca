"""The MAP-path refinement (``map_refine``): on noise-free keypoints of the tracker's own body
it removes a leg-angle bias of the MAP (in the image plane of a side view), keeps a correct
path where it is, stays at the MAP when held tightly to it, and only ever lowers its
objective; other likelihoods are not refined; a MAP too far along the viewing ray comes back
(the keypoints see a path's depth, the pull towards the MAP only weakly holds it). Its lateral balance term puts a stance foot
under the body where a side view cannot tell (the walk of these tests keeps its feet a hip
width apart on every frame, not a walker's gait: the other tests run without that term). Its
ground term (``ground_sd``, default ``map_refine.GROUND_SD``) holds a short torso's depth on a walk
with its soles on the ground; the other walks float (pelvis 0.87 m up), so the other tests run
without it (``ground_sd=None``)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.track.likelihood_keypoints import KeypointLikelihood
from problems.track.map_refine import refine_path, refined_path, single_support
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
    out = refine_path(joints_of(biased, DIMS), likelihood, DIMS, FPS, balance_sd=None, ground_sd=None)
    assert start > 40.0
    assert _error_mm(out.joints, joints) < 5.0, (start, _error_mm(out.joints, joints))  # 87.6 -> 1.4 mm
    assert out.steps > 0 and all(np.diff(out.objective) < 0)


def test_a_correct_path_stays_and_a_tight_pull_keeps_the_map(scene) -> None:
    truth, joints, likelihood = scene
    kept = refine_path(joints, likelihood, DIMS, FPS, start=truth, balance_sd=None, ground_sd=None)
    assert _error_mm(kept.joints, joints) < 1.0
    biased = truth.copy()
    biased[:, COL["l_leg"]] += 0.15
    map_joints = joints_of(biased, DIMS)
    held = refine_path(map_joints, likelihood, DIMS, FPS, near_m=1e-4, start=biased, balance_sd=None, depth_sd=None,
                       ground_sd=None)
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


def _feet(left_x: np.ndarray, left_z: np.ndarray, right_x: np.ndarray, right_z: np.ndarray) -> np.ndarray:
    """(T, 18, 3) joints whose soles (heel, mtp, toe) are at the given x, z (m) per frame."""
    joints = np.zeros((len(left_x), len(JOINT_NAMES), 3))
    for side, x, z in (("l", left_x, left_z), ("r", right_x, right_z)):
        for part, dx in (("heel", -0.05), ("mtp", 0.1), ("toe", 0.15)):
            k = JOINT_NAMES.index(f"{side}_{part}")
            joints[:, k, 0], joints[:, k, 2] = x + dx, z
    return joints


def test_single_support_is_one_still_lowest_foot() -> None:
    t = np.arange(10)
    right_x = 0.05 * np.minimum(t, 4)  # 1.5 m/s at 30 Hz, still from frame 4
    right_z = np.where(t < 5, 0.1, 0.0)  # in the air, then down: double support
    single = single_support(_feet(np.zeros(10), np.zeros(10), right_x, right_z), FPS)
    assert single[:5, 0].all() and not single[5:].any() and not single[:, 1].any()
    moving = single_support(_feet(0.05 * t, np.zeros(10), 0.05 * t, np.zeros(10)), FPS)  # both feet at 1.5 m/s
    assert not moving.any()


def test_balance_puts_the_stance_foot_under_the_body(scene) -> None:
    """A side view does not see the stance foot's lateral placement: the truth's left leg is
    adducted (ankle under the pelvis), the MAP's is not (ankle a hip width out), and both
    project alike. The balance term brings the refined stance ankle under the pelvis; without
    it the refinement keeps the MAP's placement."""
    truth = _walk_params()
    truth[:, COL["l_hip_front"]] = -0.1  # adducted: the stance foot under the pelvis
    joints = joints_of(truth, DIMS)
    motion = Motion(fps=FPS, up=np.array([0.0, 0.0, 1.0]), source="test", names=JOINT_NAMES, positions=joints)
    camera = default_camera(motion, margin_m=3.7)  # 8 m away, as the evaluation's walk (7.8 m)
    kp = render_keypoints(motion, camera, np.random.default_rng(0), noise_px=2.0, dropout=0.0)
    likelihood = KeypointLikelihood([(kp, camera)])
    map_params = truth.copy()
    map_params[:, COL["l_hip_front"]] = 0.0
    single = np.zeros((T, 2), dtype=bool)
    single[:, 0] = True
    ankle = JOINT_NAMES.index("l_ankle")

    def lateral(j: np.ndarray) -> np.ndarray:  # the left ankle's offset from the pelvis along world y (m)
        return j[:, ankle, 1] - j[:, 0, 1]

    map_joints = joints_of(map_params, DIMS)
    kept = refine_path(map_joints, likelihood, DIMS, FPS, start=map_params, balance_sd=None, ground_sd=None)
    balanced = refine_path(map_joints, likelihood, DIMS, FPS, start=map_params, single=single, ground_sd=None)
    gap = lambda j: float(np.mean(np.abs(lateral(j) - lateral(joints))) * 1000)  # noqa: E731
    assert gap(map_joints) > 60.0
    assert gap(kept.joints) > 0.8 * gap(map_joints)  # measured 80.0 -> 72.9 mm
    assert gap(balanced.joints) < 0.3 * gap(kept.joints), (gap(map_joints), gap(kept.joints), gap(balanced.joints))
    assert np.all(np.abs(lateral(balanced.joints)) < np.abs(lateral(kept.joints)))  # 18.0 mm from the truth's


def test_a_map_too_far_along_the_ray_comes_back(scene) -> None:
    """The MAP path shifted 0.2 m back along each frame's ray from a side camera 8 m away
    (the turning walk's offset: +187 mm), noise-free keypoints of the tracker's body: the
    body's image size and its feet's image heights see that over the path, so the refinement
    brings it back (measured 3.5 mm; with 2 px noise, seeds 0-3: -40 to +24 mm over these 15
    frames); with the centroid held along the ray as across it (``depth_sd`` None, the pull
    before ``DEPTH_SD``) it stays (190.8 mm)."""
    truth = _walk_params()
    joints = joints_of(truth, DIMS)
    motion = Motion(fps=FPS, up=np.array([0.0, 0.0, 1.0]), source="test", names=JOINT_NAMES, positions=joints)
    camera = default_camera(motion, margin_m=3.7)
    kp = render_keypoints(motion, camera, np.random.default_rng(0), noise_px=0.0, dropout=0.0)
    likelihood = KeypointLikelihood([(kp, camera)])
    ray = joints[:, 0] - camera.center
    ray[:, 2] = 0.0
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    far = joints + 0.2 * ray[:, None, :]
    start = truth.copy()
    start[:, :3] += 0.2 * ray

    def depth_mm(j: np.ndarray) -> float:  # mean pelvis offset along the ray from the truth's
        return float(np.mean(np.einsum("tc,tc->t", j[:, 0] - joints[:, 0], ray)) * 1000)

    held = refine_path(far, likelihood, DIMS, FPS, start=start, balance_sd=None, depth_sd=None, ground_sd=None)
    back = refine_path(far, likelihood, DIMS, FPS, start=start, balance_sd=None, ground_sd=None)
    assert depth_mm(held.joints) > 150.0, depth_mm(held.joints)
    assert abs(depth_mm(back.joints)) < 10.0, (depth_mm(held.joints), depth_mm(back.joints))
    assert _error_mm(back.joints, joints) < 10.0, _error_mm(back.joints, joints)  # 186.7 -> 3.3 mm


def test_the_ground_term_holds_a_short_torso_s_depth() -> None:
    """A body whose torso (lumbar, neck, head) is 5 % short, refined on noise-free keypoints of
    a walk with its lowest sole on the ground z = 0 on every frame, side camera 8 m away: the
    short torso's image size pulls the path nearer along the ray (measured -132.5 mm, the soles
    15 mm up); the ground term (``ground_sd`` 3 cm, ``ground_contact.GROUND_SIGMA_M``) holds
    part of it (-111.0 mm, 9 mm up): the occluded walk of results/track/aa9b721's seed 3 (the
    keypoint body's torso 3.9 % short, its pelvis 89 mm near). With the right body a correct
    path stays, its soles on the ground."""
    import dataclasses

    from problems.track.ground_contact import GROUND_SIGMA_M
    from problems.track.map_refine import GROUND_SD, SOLES

    truth = _walk_params()
    truth[:, COL["pelvis_z"]] -= joints_of(truth, DIMS)[:, list(SOLES), 2].min(axis=1)  # soles on the ground
    joints = joints_of(truth, DIMS)
    motion = Motion(fps=FPS, up=np.array([0.0, 0.0, 1.0]), source="test", names=JOINT_NAMES, positions=joints)
    camera = default_camera(motion, margin_m=3.7)
    likelihood = KeypointLikelihood([(render_keypoints(motion, camera, np.random.default_rng(0), noise_px=0.0,
                                                       dropout=0.0), camera)])
    ray = joints[:, 0] - camera.center
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    short = dataclasses.replace(DIMS, **{k: 0.95 * getattr(DIMS, k) for k in ("lumbar_height", "neck_height",
                                                                            "head_height")})

    def depth_mm(j: np.ndarray) -> float:  # mean pelvis offset along the ray from the truth's
        return float(np.mean(np.einsum("tc,tc->t", j[:, 0] - joints[:, 0], ray)) * 1000)

    free = refine_path(joints, likelihood, short, FPS, balance_sd=None, ground_sd=None)
    held = refine_path(joints, likelihood, short, FPS, balance_sd=None)  # the default: GROUND_SD
    assert GROUND_SD == GROUND_SIGMA_M
    assert depth_mm(free.joints) < -100.0, depth_mm(free.joints)
    assert abs(depth_mm(held.joints)) < abs(depth_mm(free.joints)) - 15.0, (depth_mm(free.joints),
                                                                           depth_mm(held.joints))
    lowest = [float(np.mean(r.joints[:, list(SOLES), 2].min(axis=1))) for r in (free, held)]
    assert lowest[1] < lowest[0], lowest
    assert all(np.diff(held.objective) < 0)
    kept = refine_path(joints, likelihood, DIMS, FPS, start=truth, balance_sd=None, ground_sd=GROUND_SIGMA_M)
    assert _error_mm(kept.joints, joints) < 2.0  # 1.6 mm (1.7 without the term: its optimum is not the truth)
    assert np.max(np.abs(kept.joints[:, list(SOLES), 2].min(axis=1))) < 2e-3  # 1.6 mm
