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

import numpy as np

from problems.track.moves import moves_for
from problems.track.pipeline import make_prior

FIELDS = ("origin", "heading", "x", "psi", "drift", "angle_drift")


def _flat(joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
    return np.zeros(int(np.sum(rows)) if rows.dtype == bool else len(rows))


def test_walker_moves_rebuild_the_priors_state() -> None:
    prior, _ = make_prior("anthropomorphic", 30.0, 1.7)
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


def test_walker_moves_keep_the_drift_transition() -> None:
    prior, _ = make_prior("anthropomorphic", 30.0, 1.7)
    rng = np.random.default_rng(2)
    n = 400
    start = prior.initial(n, rng)
    state = prior.step(start, rng)
    moves = moves_for(prior)
    for _ in range(8):
        state, _, rate = moves(start, state, np.zeros(n), 0.0, 3, _flat, rng)
    assert rate > 0.05
    for values, sd in ((state.drift, prior.origin_sd), (state.angle_drift, prior.angle_sd)):
        se = sd / np.sqrt(n)
        assert np.all(np.abs(values.mean(axis=0)) < 5 * se)
        assert np.all(np.abs(values.std(axis=0) - sd) < 5 * sd / np.sqrt(2 * n))
    assert not np.any(prior.stepper.past_strike(state.x, state.active))
