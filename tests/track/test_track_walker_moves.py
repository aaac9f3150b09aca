"""The walker priors' Metropolis moves (``problems.track.moves.WalkerMoves``) on the walker's
own state: the stance origin's drift, the walker's angles (``WalkerPrior.angle_sd``) and the
heading, which on a heel-strike frame also turns the walker's plane.

* The moves' parametrisation is exact: with no sweep, rebuilding each particle from its
  move vector gives back the prior's own state (origin, heading, angles, DOFs, drifts) to
  1e-12 on every frame, heel-strike frames (plane turned about the contact) included.
* With a flat likelihood the moves leave the transition invariant: after many sweeps the
  origin drift and the angle displacement are still N(0, sd^2) per coordinate (mean and sd
  within 5 standard errors), and no walker is left with its swing foot through the ground
  (the angle diffusion is truncated to states the walker can reach).
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from problems.track.moves import moves_for
from problems.track.pipeline import make_prior
from problems.track.priors.body_pose import plane_axes

FIELDS = ("origin", "heading", "x", "psi", "drift", "angle_drift")


@pytest.fixture(scope="module")
def prior():
    """The tracker's AW prior (origin placement, angle diffusion) for a 1.7 m person at 30 fps."""
    return make_prior("anthropomorphic", 30.0, 1.7)[0]


def _flat(joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
    return np.zeros(int(np.sum(rows)) if rows.dtype == bool else len(rows))


def test_walker_moves_rebuild_the_priors_state(prior) -> None:
    rng = np.random.default_rng(1)
    state, moves = prior.initial(20, rng), moves_for(prior)
    worst, strikes = 0.0, 0
    for _ in range(25):
        before, state = state, prior.step(state, rng)
        strikes += int(np.sum(~np.isclose(state.stride_time, before.stride_time + prior.dt)))
        out, _, _ = moves(before, state, np.zeros(state.n), 0.0, 0, _flat, rng)
        worst = max(worst, max(float(np.max(np.abs(getattr(out, f) - getattr(state, f)))) for f in FIELDS))
    assert strikes > 10
    assert worst < 1e-12


def _first_strike_frame(prior, n: int, rng: np.random.Generator):
    """(state before, state after) of the first frame on which every particle strikes (the
    walkers' phase noise off: with it the copies strike on different frames)."""
    start = prior.initial(1, rng, phase=0.9).take(np.zeros(n, dtype=int))
    common = copy.copy(prior)
    common.phase_sd = 0.0
    for _ in range(30):
        state = common.step(start, rng)
        if np.all(~np.isclose(state.stride_time, start.stride_time + prior.dt)):
            return start, state
        start = state
    raise AssertionError("no common heel strike")


def test_walker_moves_keep_the_drift_transition(prior) -> None:
    rng = np.random.default_rng(2)
    n = 400
    start, state = _first_strike_frame(prior, n, rng)
    moves = moves_for(prior)
    for _ in range(8):
        state, _, rate = moves(start, state, np.zeros(n), 0.0, 3, _flat, rng)
    assert rate > 0.05
    np.testing.assert_array_equal(state.placement, state.drift)  # a strike frame: the new placement
    for values, sd in ((state.drift, prior.origin_sd), (state.angle_drift, prior.angle_sd)):
        se = sd / np.sqrt(n)
        assert np.all(np.abs(values.mean(axis=0)) < 5 * se)
        assert np.all(np.abs(values.std(axis=0) - sd) < 5 * sd / np.sqrt(2 * n))
    assert not np.any(prior.stepper.past_strike(state.x, state.active))


def test_stance_foot_never_slides_between_heel_strikes(prior) -> None:
    """With the tracker's noise (origin placement, angle diffusion, 3D DOFs) the stance
    contact only rolls between heel strikes: contact(t+1) - contact(t) - (rolling along the
    plane) = 0, and the origin and the drift move on strike frames only, also after moves."""
    rng = np.random.default_rng(4)
    state, moves = prior.initial(30, rng, speed_sd=0.3, heading_sd=0.2), moves_for(prior)
    worst, strikes = 0.0, 0
    for _ in range(40):
        before = state
        state = prior.step(before, rng)
        state, _, _ = moves(before, state, np.zeros(state.n), 0.5, 1, _flat, rng)
        same = np.isclose(state.stride_time, before.stride_time + prior.dt) & ~state.fallen
        strikes += int(np.sum(~same))
        forward = plane_axes(state.heading, prior.slope)[:, :, 0]
        roll = (prior.stepper.contact_x(state.x) - prior.stepper.contact_x(before.x))[:, None] * forward
        slide = prior.contact(state) - prior.contact(before) - roll
        worst = max(worst, float(np.max(np.abs(slide[same]), initial=0.0)))
        np.testing.assert_array_equal(state.origin[same], before.origin[same])
        np.testing.assert_array_equal(state.drift[same], 0.0)
    assert strikes > 20
    assert worst < 1e-12


def test_placement_moves_sample_the_stance_placement_posterior(prior) -> None:
    """``PlacementMoves`` on a Gaussian toy likelihood of the pelvis (sd s per frame, k
    earlier frames of the stance, the current frame tempered by beta) samples the exact
    conjugate posterior of the placement d: precision 1/origin_sd^2 + (k + beta)/s^2; and a
    move translates the origin, the current joints and the stance's earlier joints (only
    those) by the same displacement."""
    from problems.track.moves import PlacementMoves, StanceHistory

    rng = np.random.default_rng(5)
    n, k, frame, beta, s = 3000, 4, 10, 0.6, 0.04
    sd = prior.origin_sd
    base = prior.initial(1, rng)
    d0 = np.array([0.01, -0.02])
    state = dataclasses.replace(base, placement=d0[None]).take(np.zeros(n, dtype=int))
    pelvis = rng.normal(size=(frame + 1, 2))  # pelvis (x, y) of frames 0..frame as first drawn
    target = pelvis + rng.normal(scale=0.05, size=pelvis.shape)  # the toy observations
    slots = np.zeros((n, 6, 3, 3))
    for j in range(k):
        slots[:, j, 0, :2] = pelvis[frame - 1 - j]
    slots[:, k:] = 7.0  # not part of the stance: never moved
    history = StanceHistory(slots, np.full(n, k))
    joints = np.zeros((n, 3, 3))
    joints[:, 0, :2] = pelvis[frame]

    def likelihood_at(f: int, j: np.ndarray) -> np.ndarray:
        return -0.5 * np.sum((j[:, 0, :2] - target[f]) ** 2, axis=1) / s ** 2

    log_g = likelihood_at(frame, joints)
    moves = PlacementMoves(prior, likelihood_at)
    origin0, hist0 = state.origin.copy(), history.joints.copy()
    for _ in range(12):
        state, joints, history, log_g = moves(frame, state, joints, history, log_g, beta, 4, rng)
    frames = np.arange(frame - k, frame)
    precision = 1 / sd ** 2 + (k + beta) / s ** 2
    mean = (np.sum(target[frames] - pelvis[frames] + d0, axis=0) + beta * (target[frame] - pelvis[frame] + d0)) / (
        s ** 2 * precision)
    d = state.placement
    se = precision ** -0.5 / np.sqrt(n)
    assert np.all(np.abs(d.mean(axis=0) - mean) < 5 * se)
    assert np.all(np.abs(d.std(axis=0) - precision ** -0.5) < 5 * precision ** -0.5 / np.sqrt(2 * n))
    shift = d - d0
    np.testing.assert_allclose(state.origin[:, :2] - origin0[:, :2], shift, atol=1e-12)
    np.testing.assert_allclose(joints[:, 0, :2] - pelvis[frame], shift, atol=1e-12)
    np.testing.assert_allclose(history.joints[:, :k, 0, :2] - hist0[:, :k, 0, :2], np.repeat(shift[:, None], k, 1),
                               atol=1e-12)
    np.testing.assert_array_equal(history.joints[:, k:], hist0[:, k:])
    np.testing.assert_allclose(log_g, likelihood_at(frame, joints), atol=1e-9)


def test_stance_path_puts_each_stance_at_its_final_placement() -> None:
    """The MAP path of a walker with placement moves: frame s of a stance ending at frame e
    is translated by origin[e] - origin[s] (what the later moves did to that frame)."""
    from problems.track.pipeline import stance_path

    rng = np.random.default_rng(6)
    joints = rng.normal(size=(7, 4, 3))
    origin = np.cumsum(rng.normal(size=(7, 3)), axis=0)
    count = np.array([0, 1, 2, 0, 1, 2, 3])  # stances: frames 0-2, 3-6
    out = stance_path(joints, origin, count)
    for a, b in ((0, 3), (3, 7)):
        for f in range(a, b):
            np.testing.assert_allclose(out[f], joints[f] + origin[b - 1] - origin[f], atol=1e-12)


def test_walker_moves_keep_the_torso_coupling_transition() -> None:
    """The video tracker's walker (``TRACKING_TORSO_COUPLING["video"]``): with a flat
    likelihood the moves keep the torso heading's coupled (3.17) transition, mean
    psi + dt alpha psidot + dt^2 K (plane heading - psi) and sd dt^2 sigma (within 5
    standard errors; the uncoupled row's mean is 10 sd away)."""
    from problems.track.tracking_calibration import TRACKING_HEADING_ROW, TRACKING_TORSO_COUPLING
    from problems.track.priors.state import DOF

    video = make_prior("anthropomorphic", 30.0, 1.7, likelihood="video")[0]
    assert video.torso_coupling == TRACKING_TORSO_COUPLING["video"] > 0
    assert make_prior("anthropomorphic", 30.0, 1.7)[0].torso_coupling == TRACKING_TORSO_COUPLING["keypoints"]
    rng = np.random.default_rng(4)
    n, up = 400, DOF["torso_up"]
    one = video.initial(1, rng, phase=0.3, heading=0.2)
    psi = one.psi.copy()
    psi[:, up] = 0.5
    start = dataclasses.replace(one, psi=psi, psi_prev=psi.copy()).take(np.zeros(n, dtype=int))
    state = video.step(start, rng)
    assert np.all(np.isclose(state.stride_time, start.stride_time + video.dt))  # no heel strike
    moves = moves_for(video)
    for _ in range(8):
        state, _, rate = moves(start, state, np.zeros(n), 0.0, 3, _flat, rng)
    alpha, _, _, sigma = TRACKING_HEADING_ROW
    dt = video.dt
    mean = 0.5 + dt * dt * video.torso_coupling * (0.2 - 0.5)
    sd = dt * dt * sigma
    values = state.psi[:, up]
    assert rate > 0.05 and alpha == 0.75
    assert abs(values.mean() - mean) < 5 * sd / np.sqrt(n)
    assert abs(values.std() - sd) < 5 * sd / np.sqrt(2 * n)


def test_aw_leg_fix_by_likelihood() -> None:
    """``tracking_calibration.TRACKING_LEG_FIX``: video tracks with the thighs 0.17 rad forward and the
    stance knee resting at 0.15 rad; keypoints keep Table 3.1's walker (offset 0, rest 0)."""
    from problems.track.tracking_calibration import TRACKING_LEG_FIX
    from problems.track.priors.dofs3d import STANCE_KNEE

    assert dict(TRACKING_LEG_FIX) == {"video": (0.17, 0.15), "keypoints": (0.0, 0.0)}
    keypoints, video = (make_prior("anthropomorphic", 30.0, 1.7, likelihood=k)[0] for k in ("keypoints", "video"))
    assert keypoints.thigh_offset == 0.0 and keypoints.rows["stance_knee"] == STANCE_KNEE
    assert video.thigh_offset == 0.17 and video.rows["stance_knee"].rest == 0.15
