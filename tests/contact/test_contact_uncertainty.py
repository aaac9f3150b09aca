"""Issue 15 items 1-2: impulse-momentum of the estimate, Laplace standard deviations against
the spread over noisy replicas, and the fall-back on ``up`` when the plane is undetermined."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import Environment, plane_normal
from problems.contact.distribution import distribute
from problems.contact.fit import estimate
from problems.contact.kinematics import contact_data, kinematics
from problems.contact.objective import impulse_gap, wrench_scale
from problems.contact.synthetic import Drop, simulate_drop
from problems.contact.uncertainty import TILT_PRIOR_DEG, TILT_STD_MAX_DEG, estimate_with_uncertainty, laplace

UP = np.array([0.0, 0.0, 1.0])
TRUTH = Environment(plane_normal(np.radians(4.0), np.radians(-3.0), UP), 0.08, 15.0, 3.0, 2.0)
FPS = 120.0


@pytest.fixture(scope="module")
def drop(body):
    """A locked-joint body tumbling onto a tilted plane, 120 Hz, points near the ground."""
    _, q = simulate_drop(body, TRUTH, Drop(body.reference_q()), FPS)
    kin = kinematics(body, q, FPS)
    return q, kin, contact_data(body, kin, UP)


def _com_velocity(body, q: np.ndarray) -> np.ndarray:
    """Whole-body centre-of-mass velocity (m/s) at the first and last frame, by one-sided
    second-order differences of the segment-mass-weighted COM positions."""
    masses = np.array([s.mass.mass for s in body.skeleton.segments])
    com = np.array([np.asarray(body.segment_frames(qk)[0]) @ masses / masses.sum() for qk in q])
    start = (-3 * com[0] + 4 * com[1] - com[2]) * FPS / 2
    end = (3 * com[-1] - 4 * com[-2] + com[-3]) * FPS / 2
    return np.stack([start, end])


def test_needed_force_is_the_impulse_momentum_balance(body, drop):
    """Mean over the clip of the root force without contact along up (what any contact must
    supply on average) = m g + m (v_end - v_start) / duration, with the COM velocities
    computed independently from the segment positions (O(dt^2) apart: 0.5 % of m g)."""
    q, kin, data = drop
    v = _com_velocity(body, q)
    duration = (len(q) - 1) / FPS
    balance = body.total_mass * (STANDARD_GRAVITY + (v[1] - v[0]) @ UP / duration)
    # the model frames run from 1 to T-2; their forward differences telescope between them
    assert np.mean(data.root0[:, :3] @ UP) == pytest.approx(balance, abs=0.005 * body.total_mass * STANDARD_GRAVITY)


def test_impulse_constraint_holds_and_reported_forces_meet_it(drop):
    """With the constraint the law's mean vertical force equals the needed mean to solver
    precision; the reported (distributed) forces meet it within 1 % of m g without it."""
    _, _, data = drop
    constrained = estimate(data, impulse=True)
    assert constrained.success, constrained.status
    assert abs(float(impulse_gap(data)(constrained.theta))) < 1e-8
    # the constraint removes a direction: no parameter is less certain with it
    with_constraint, without = laplace(data, constrained).std, laplace(data, estimate(data)).std
    assert np.all(np.isfinite(with_constraint)) and np.all(with_constraint <= without * (1 + 1e-3))
    free = estimate(data)
    forces = distribute(data, free.environment)
    weight = data.mass * STANDARD_GRAVITY
    needed = np.mean(data.root0[:, :3] @ UP)
    assert np.mean(forces.sum(axis=1) @ UP) == pytest.approx(needed, abs=0.01 * weight)


def _replicas(data, rho: float, n: int = 30, scale: float = 30.0):
    """Estimates over ``n`` replicas with AR(1) noise (lag-1 correlation ``rho``, standard
    deviation ``scale`` N or N m) on every root-wrench component, and the Laplace result of
    the first replica."""
    rng = np.random.default_rng(0)
    thetas, first = [], None
    for k in range(n):
        white = rng.normal(size=data.root0.shape)
        noise = np.empty_like(white)
        noise[0] = white[0]
        for t in range(1, len(white)):
            noise[t] = rho * noise[t - 1] + np.sqrt(1 - rho ** 2) * white[t]
        noisy = dataclasses.replace(data, root0=data.root0 + scale * noise)
        est = estimate(noisy)
        assert est.success, est.status
        thetas.append(est.theta)
        if k == 0:
            first = laplace(noisy, est)
    return np.array(thetas), first


@pytest.mark.slow
def test_laplace_std_matches_the_spread_over_noisy_replicas(drop):
    """White noise of 30 N (N m) on every root-wrench component, 30 replicas: the Laplace
    standard deviation of every parameter is within [0.65, 1.5] of the replicas' sample
    standard deviation (the sampling error of a 30-sample std is ~13 %: about 3 sigma),
    and the residuals show no correlation to correct for (kappa < 1.3)."""
    _, _, data = drop
    thetas, spread = _replicas(data, 0.0)
    assert not spread.at_bound.any()
    assert spread.correlation_factor < 1.3
    ratio = spread.std / np.std(thetas, axis=0, ddof=1)
    assert np.all((ratio > 0.65) & (ratio < 1.5)), ratio


@pytest.mark.slow
def test_laplace_std_with_correlated_residuals_is_not_overconfident(drop):
    """AR(1) noise with lag-1 correlation 0.8 (as smoothed poses give): the measured
    autocorrelation is 0.8 +- 0.1, and with its variance inflation the Laplace standard
    deviations are within [0.65, 2] of the replicas' spread: not overconfident, and
    conservative by at most 2 (kappa assumes the parameters' sensitivities as correlated
    as the residuals). Without it (divided by sqrt(kappa), ~3) every one would be below 0.65."""
    _, _, data = drop
    thetas, spread = _replicas(data, 0.8)
    assert spread.residual_autocorrelation == pytest.approx(0.8, abs=0.1)
    ratio = spread.std / np.std(thetas, axis=0, ddof=1)
    assert np.all((ratio > 0.65) & (ratio < 2.0)), ratio
    assert np.all(ratio / np.sqrt(spread.correlation_factor) < 0.65)


def test_undetermined_plane_falls_back_on_up(drop):
    """One frame of contact and 100 N noise: the free estimate's tilt is uncertain beyond
    the threshold, so the estimate says so and uses the prior on up: tilted less than
    3 prior standard deviations from up, with a tilt std at most the prior's."""
    _, _, data = drop
    heights = data.points @ TRUTH.normal - TRUTH.offset
    first = int(np.flatnonzero(heights.min(axis=1) < 0.005)[0])
    keep = np.arange(data.n_frames) <= first
    few = data.frames(keep)
    few = dataclasses.replace(few, root0=few.root0 + np.random.default_rng(1).normal(scale=100.0, size=few.root0.shape))
    assert laplace(few, estimate(few)).tilt_std_deg > TILT_STD_MAX_DEG
    est, spread = estimate_with_uncertainty(few)
    assert spread.plane_prior
    assert np.degrees(np.arccos(est.environment.normal @ UP)) < 3 * TILT_PRIOR_DEG
    assert spread.tilt_std_deg <= TILT_PRIOR_DEG


def test_well_determined_plane_keeps_its_estimate(drop):
    """The full noise-free drop determines the plane: no prior, tilt std far below 1 deg."""
    _, _, data = drop
    est, spread = estimate_with_uncertainty(data)
    assert not spread.plane_prior
    assert spread.tilt_std_deg < 0.1
    assert np.degrees(np.arccos(np.clip(est.environment.normal @ TRUTH.normal, -1, 1))) < 0.5


def test_reported_forces_meet_the_impulse_balance_when_frames_need_a_pull(drop):
    """Issue 15 item 1 (problems.contact.distribution): where the motion needs a pull at
    frames no point can touch (here the first 10 frames of the drop, points lifted 1 m, the
    needed force 0.5 m g into the ground), frame-by-frame pushing forces give nothing there
    and exceed the clip's needed mean by about that pull; solved together under the balance
    they meet it within 1e-5 m g per frame, still push only, and their wrench residual is
    smaller than that of the frame-by-frame forces scaled to meet it (a feasible
    alternative). Untrusted frames (weight 1e-3) take the gap: the others' normal forces
    then change by < 1 % of what the gap per contact frame would be."""
    _, _, data = drop
    weight = data.mass * STANDARD_GRAVITY
    env = estimate(data).environment
    flight = np.arange(data.n_frames) < 10
    root0, points = data.root0.copy(), data.points.copy()
    root0[flight] = 0.0
    root0[flight, :3] = -0.5 * weight * env.normal
    points[flight] += env.normal
    pulled = dataclasses.replace(data, root0=root0, points=points)
    needed = np.sum(root0[:, :3] @ env.normal) / weight
    frame_by_frame = distribute(pulled, env, impulse=False)
    assert np.all(frame_by_frame[flight] == 0.0)
    assert np.sum(frame_by_frame @ env.normal) / weight - needed == pytest.approx(0.5 * flight.sum(), abs=0.5)
    together = distribute(pulled, env)
    assert np.sum(together @ env.normal) / weight == pytest.approx(needed, abs=1e-5 * len(flight))
    assert np.all(together @ env.normal >= -1e-9) and np.all(together[flight] == 0.0)

    def residual(forces: np.ndarray) -> float:
        wrench = root0 + np.einsum("tij,tj->ti", data.maps, forces.reshape(len(forces), -1))
        return float(np.sum((wrench * wrench_scale()) ** 2))

    scaled = frame_by_frame * needed / (np.sum(frame_by_frame @ env.normal) / weight)
    assert residual(together) < residual(scaled)
    contact = np.flatnonzero(~flight)
    untrusted = np.zeros(len(flight), bool)
    untrusted[contact[len(contact) // 2:]] = True
    shared = distribute(pulled, env, untrusted=untrusted)
    assert np.sum(shared @ env.normal) / weight == pytest.approx(needed, abs=1e-5 * len(flight))
    change = np.abs((shared - frame_by_frame)[~untrusted].sum(axis=1) @ env.normal) / weight
    assert change.max() < 0.01 * 0.5 * flight.sum() / len(contact)
