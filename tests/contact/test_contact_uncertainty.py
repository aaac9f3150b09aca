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
from problems.contact.objective import impulse_gap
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
    free = estimate(data)
    forces = distribute(data, free.environment)
    weight = data.mass * STANDARD_GRAVITY
    needed = np.mean(data.root0[:, :3] @ UP)
    assert np.mean(forces.sum(axis=1) @ UP) == pytest.approx(needed, abs=0.01 * weight)


@pytest.mark.slow
def test_laplace_std_matches_the_spread_over_noisy_replicas(drop):
    """White noise of 30 N (N m) on every root-wrench component, 30 replicas: the Laplace
    standard deviation of every parameter is within [0.65, 1.5] of the replicas' sample
    standard deviation (the sampling error of a 30-sample std is ~13 %: about 3 sigma)."""
    _, _, data = drop
    rng = np.random.default_rng(0)
    thetas, laplace_std = [], None
    for k in range(30):
        noisy = dataclasses.replace(data, root0=data.root0 + rng.normal(scale=30.0, size=data.root0.shape))
        est = estimate(noisy)
        assert est.success, est.status
        thetas.append(est.theta)
        if k == 0:
            spread = laplace(noisy, est)
            assert not spread.at_bound.any()
            laplace_std = spread.std
    ratio = laplace_std / np.std(thetas, axis=0, ddof=1)
    assert np.all((ratio > 0.65) & (ratio < 1.5)), ratio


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
