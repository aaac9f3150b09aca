"""Body pose of the priors: joints() has constant segment lengths over time, the stance
sole touches the walker's contact point on the ground, the kinematic prior, initial sets
from a 3D pose, the throughput measurement."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.priors.anthropomorphic import AnthropomorphicPrior
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions
from problems.track.priors.kinematic import KinematicPrior
from problems.track.priors.throughput import propagation_throughput

SEGMENTS = [("l_hip", "l_knee"), ("r_hip", "r_knee"), ("l_knee", "l_ankle"), ("r_knee", "r_ankle"),
            ("l_ankle", "l_heel"), ("l_ankle", "l_toe"), ("l_heel", "l_toe"), ("r_heel", "r_mtp"),
            ("l_hip", "r_hip"), ("pelvis", "neck"), ("neck", "head"), ("l_shoulder", "r_shoulder"),
            ("pelvis", "l_shoulder")]
VOCABULARY = {"pelvis", "lumbar", "neck", "head", "l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist",
              "r_wrist", "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle", "l_heel", "r_heel", "l_toe",
              "r_toe", "l_mtp", "r_mtp"}


@pytest.fixture(scope="module")
def aw():
    return AnthropomorphicPrior(fps=30.0)


def _lengths(joints):
    idx = {n: i for i, n in enumerate(JOINT_NAMES)}
    return np.stack([np.linalg.norm(joints[:, idx[a]] - joints[:, idx[b]], axis=-1) for a, b in SEGMENTS], axis=-1)


def _check_over_time(prior, state, rng, frames):
    first = _lengths(prior.joints(state))
    for _ in range(frames):
        state = prior.step(state, rng)
        joints = prior.joints(state)
        assert joints.shape == (state.n, len(prior.joint_names), 3) and np.all(np.isfinite(joints))
        np.testing.assert_allclose(_lengths(joints), first, atol=1e-12)
    return state


def test_joint_names_are_the_formats_vocabulary(aw):
    assert set(aw.joint_names) <= VOCABULARY and aw.joint_names == JOINT_NAMES
    assert KinematicPrior().joint_names == JOINT_NAMES


def test_aw_segment_lengths_constant_and_stance_sole_on_the_ground(aw):
    rng = np.random.default_rng(9)
    state = aw.initial(200, rng, heading=0.4, speed_sd=0.3, step_sd=0.05, heading_sd=0.5, phase=0.5)
    d = aw.dims
    first = _lengths(aw.joints(state))
    np.testing.assert_allclose(first[:, 0], d.thigh, atol=1e-12)
    np.testing.assert_allclose(first[:, 2], d.shank, atol=1e-12)
    state = _check_over_time(aw, state, rng, 40)
    joints = aw.joints(state)
    stance = np.where(state.stance_left, JOINT_NAMES.index("l_heel"), JOINT_NAMES.index("r_heel"))
    toe = np.where(state.stance_left, JOINT_NAMES.index("l_toe"), JOINT_NAMES.index("r_toe"))
    heel, tip = joints[np.arange(state.n), stance], joints[np.arange(state.n), toe]
    along = np.clip(aw.walker.foot_radius * (state.strike_angle - state.x[:, 0]), 0, d.sole_length) / d.sole_length
    contact = heel + along[:, None] * (tip - heel)
    np.testing.assert_allclose(contact, aw.contact(state), atol=1e-12)
    np.testing.assert_allclose(contact[:, 2], 0.0, atol=1e-12)


def test_kinematic_prior_random_walk(aw):
    rng = np.random.default_rng(10)
    prior = KinematicPrior(fps=30.0, dims=aw.dims)
    state = prior.initial(100, rng, walker_prior=aw, heading=0.3)
    start = prior.joints(state)[:, 0].copy()
    state = _check_over_time(prior, state, rng, 30)
    assert np.all(np.isfinite(state.pelvis))
    moved = (prior.joints(state)[:, 0] - start)[:, :2] @ np.array([np.cos(0.3), np.sin(0.3)])
    assert 0.5 < np.median(moved) < 2.5  # keeps walking forward at roughly its initial speed (1.4 m/s)
    pose = aw.joints(aw.initial(1, rng, position=(0.5, 0.5), heading=0.2))[0]
    from_pose = prior.initial_from_pose(pose, JOINT_NAMES, 3, rng, walker_prior=aw)
    np.testing.assert_allclose(from_pose.psi[:, 2], 0.2, atol=1e-12)
    assert np.max(np.linalg.norm(prior.joints(from_pose) - pose, axis=-1)) < 1e-9


def test_initial_from_pose_recovers_heading_position_and_stance(aw):
    rng = np.random.default_rng(11)
    truth = aw.initial(1, rng, position=(2.0, 1.0), heading=-0.7, phase=0.4, stance_left=False)
    pose = aw.joints(truth)[0]
    fitted = aw.initial_from_pose(pose, JOINT_NAMES, 5, rng)
    assert np.all(~fitted.stance_left)
    np.testing.assert_allclose(fitted.heading, -0.7, atol=1e-12)
    joints = aw.joints(fitted)
    np.testing.assert_allclose(joints[:, 0, :2], [[2.0, 1.0]] * 5, atol=1e-12)
    assert np.max(np.linalg.norm(joints - pose, axis=-1)) < 0.05
    with pytest.raises(ValueError, match="l_knee"):
        aw.initial_from_pose(pose[[0, 6, 7]], ["pelvis", "l_hip", "r_hip"], 5, rng)


def test_body_dimensions_for_leg_length():
    d = BodyDimensions.for_leg_length(0.9)
    assert abs(d.thigh + d.shank + d.ankle_height - 0.9) < 1e-15


def test_throughput_mapped_beats_the_loop(aw):
    out = propagation_throughput(aw, 400, frames=1, loop_particles=10)
    for level in ("function", "stepper", "prior"):
        assert out[f"{level}_mapped_s"] > 0 and out[f"{level}_loop_s"] > 0
    assert out["stepper_ratio"] > 5


def test_kw_prior_joints_and_walker_dofs():
    from problems.track.priors.kneed import KneedPrior
    from problems.track.priors.state import DOF

    prior = KneedPrior(fps=30.0, substeps=4, height_m=1.7, compile_c=False)
    rng = np.random.default_rng(13)
    state = prior.initial(40, rng, speed_kmh=4.8, step_length=0.65, phase=0.3, heading=1.0)
    np.testing.assert_allclose(prior.joints(state)[:, 0, :2], [[0.0, 0.0]] * 40, atol=1e-12)
    state = _check_over_time(prior, state, rng, 12)
    np.testing.assert_allclose(state.psi[:, DOF["torso_side"]], -state.x[:, 0])
    knee = np.where(state.stance_left, state.psi[:, DOF["l_knee"]], state.psi[:, DOF["r_knee"]])
    np.testing.assert_allclose(knee, state.x[:, 1] - state.x[:, 2])


def test_priors_clis_reject_bad_input(capsys):
    from problems.track.priors import reproduce, throughput

    assert throughput.main(["--particles", "0"]) == 2
    assert reproduce.main(["--substeps", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("error:") for line in err)


def test_kw_initial_from_pose():
    from problems.track.priors.kneed import KneedPrior

    prior = KneedPrior(fps=30.0, substeps=4, compile_c=False)
    rng = np.random.default_rng(14)
    truth = prior.initial(1, rng, position=(-1.0, 3.0), heading=2.0, phase=0.5)
    pose = prior.joints(truth)[0]
    fitted = prior.initial_from_pose(pose, JOINT_NAMES, 3, rng)
    np.testing.assert_allclose(fitted.heading, 2.0, atol=1e-12)
    np.testing.assert_allclose(prior.joints(fitted)[:, 0, :2], [[-1.0, 3.0]] * 3, atol=1e-12)
    assert np.max(np.linalg.norm(prior.joints(fitted) - pose, axis=-1)) < 0.05


def test_thighs_follow_the_walker_and_take_copies(aw):
    from problems.track.priors.pose_fit import fit_walker_pose

    rng = np.random.default_rng(15)
    state = aw.initial(6, rng, heading=0.9, speed_sd=0.5, step_sd=0.1, phase=0.6)
    for k, pose in enumerate(aw.joints(state)):
        fit = fit_walker_pose(pose, list(JOINT_NAMES))
        assert fit.stance_left == state.stance_left[k]
        np.testing.assert_allclose([fit.stance_angle, fit.swing_angle], state.x[k, :2], atol=1e-12)
    picked = state.take(np.array([5, 0, 0]))
    assert picked.n == 3 and picked.extra["kappa_stride"].shape == (3,)
    np.testing.assert_array_equal(picked.x[1], state.x[0])
    picked.x[1, 0] = 99.0
    assert state.x[0, 0] != 99.0
    kin = KinematicPrior(dims=aw.dims).initial(4, rng, walker_prior=aw).take([3, 3])
    assert kin.n == 2 and np.array_equal(kin.legs[0], kin.legs[1])


def test_prior_joint_names_are_distinct_names_of_the_formats_vocabulary():
    """The prior's joint list is a subset (own order) of FORMATS.md's vocabulary, not a rival one."""
    from problems.mocap.motion import JOINT_NAMES as VOCABULARY

    assert len(set(JOINT_NAMES)) == len(JOINT_NAMES)
    assert set(JOINT_NAMES) <= set(VOCABULARY), set(JOINT_NAMES) - set(VOCABULARY)


def test_leg_line_puts_the_walker_leg_on_the_hip_ankle_line(aw):
    """``leg_line``: the 3D leg's hip -> ankle line has the walker's leg angle (to 1e-12, the
    out-of-plane DOFs at their rest 0) with the knees flexed; the thigh leads it by the
    knee's flexion; ``initial_from_pose`` of such a pose recovers heading, position, stance
    and pose as for the thigh convention."""
    import copy

    from problems.track.priors.body_pose import plane_axes

    rng = np.random.default_rng(12)
    line = copy.copy(aw)
    line.leg_line = True
    truth = line.initial(4, rng, position=(1.0, -1.0), heading=0.4, phase=0.3)
    joints, f = line.joints(truth), plane_axes(truth.heading, 0.0)[:, :, 0]
    idx = {n: i for i, n in enumerate(JOINT_NAMES)}

    def sagittal(a, b):
        d = joints[:, idx[b]] - joints[:, idx[a]]
        return np.arctan2(np.einsum("nk,nk->n", d, f), -d[:, 2])

    legs = line.leg_angles(truth.x, truth.stance_left)
    swing = np.where(truth.stance_left, 1, 0)
    assert np.all(truth.psi[np.arange(4), np.where(truth.stance_left, 8, 7)] > 0.3)  # swing knee flexed
    for k, side in enumerate("lr"):
        np.testing.assert_allclose(sagittal(f"{side}_hip", f"{side}_ankle"), legs[:, k], atol=1e-12)
    thigh = np.array([sagittal(f"{s}_hip", f"{s}_knee") for s in "lr"]).T
    assert np.all(thigh[np.arange(4), swing] - legs[np.arange(4), swing] > 0.05)
    fitted = line.initial_from_pose(joints[0], JOINT_NAMES, 3, rng)
    assert np.all(fitted.stance_left == truth.stance_left[0])
    np.testing.assert_allclose(fitted.heading, 0.4, atol=1e-12)
    assert np.max(np.linalg.norm(line.joints(fitted) - joints[0], axis=-1)) < 0.05


def test_thigh_offset_turns_both_thighs_forward_and_round_trips(aw):
    """``thigh_offset``: both thighs' sagittal angles are the walker's leg angles + the offset
    (to 1e-12, out-of-plane DOFs at rest 0); ``initial_from_pose`` of such a pose recovers the
    walker's angles (the phase search subtracts the offset), heading, stance and pose."""
    import copy

    from problems.track.priors.body_pose import plane_axes
    from problems.track.priors.pose_fit import fit_walker_pose

    rng = np.random.default_rng(13)
    ahead = copy.copy(aw)
    ahead.thigh_offset = 0.17
    truth = ahead.initial(4, rng, position=(1.0, -1.0), heading=0.4, phase=0.3)
    joints, f = ahead.joints(truth), plane_axes(truth.heading, 0.0)[:, :, 0]
    idx = {n: i for i, n in enumerate(JOINT_NAMES)}
    legs = ahead.leg_angles(truth.x, truth.stance_left)
    for k, side in enumerate("lr"):
        d = joints[:, idx[f"{side}_knee"]] - joints[:, idx[f"{side}_hip"]]
        np.testing.assert_allclose(np.arctan2(np.einsum("nk,nk->n", d, f), -d[:, 2]), legs[:, k] + 0.17, atol=1e-12)
    fit = fit_walker_pose(joints[0], list(JOINT_NAMES))
    assert fit.stance_angle - 0.17 == pytest.approx(truth.x[0, 0], abs=1e-12)
    fitted = ahead.initial_from_pose(joints[0], JOINT_NAMES, 3, rng)
    assert np.all(fitted.stance_left == truth.stance_left[0])
    np.testing.assert_allclose(fitted.heading, 0.4, atol=1e-12)
    assert np.max(np.linalg.norm(ahead.joints(fitted) - joints[0], axis=-1)) < 0.05
