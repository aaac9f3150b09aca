"""The walker's heading turned by its step's placement (``problems/track/priors/step_turn.py``,
``WalkerPrior.step_turn``; a measured option, off by default):

* geometry: a placement d to the left of a step of length L turns the plane by atan(d / L) at
  gain 1 (a placement along the step does not turn it); gain 0 gives the torso heading itself;
* the moves' parametrisation stays exact with the option on: with no sweep, rebuilding each
  particle from its move vector gives back the prior's own state to 1e-12 on every frame,
  heel-strike frames (the plane turned by torso_up and the placement) included, and some
  struck walkers' headings do differ from their torso_up (the option acts).
"""

from __future__ import annotations

import copy

import numpy as np

from problems.track.moves import moves_for
from problems.track.pipeline import make_prior
from problems.track.priors.body_pose import plane_axes
from problems.track.priors.state import DOF
from problems.track.priors.step_turn import strike_heading

FIELDS = ("origin", "heading", "x", "psi", "drift", "angle_drift")


def test_a_sideways_placement_turns_the_step_by_its_angle() -> None:
    heading = np.array([0.3, -1.2, 2.0])
    axes = plane_axes(heading, 0.0)
    left, forward = axes[:, :2, 1], axes[:, :2, 0]
    torso = heading + np.array([0.01, -0.02, 0.0])
    drift = np.stack([0.1 * left[0], 0.05 * forward[1], -0.2 * left[2]])
    shift = np.array([0.7, 0.6, 0.8])
    turned = strike_heading(torso, drift, shift, axes, 1.0)
    np.testing.assert_allclose(turned - torso, [np.arctan2(0.1, 0.7), 0.0, np.arctan2(-0.2, 0.8)], atol=1e-12)
    half = strike_heading(torso, drift, shift, axes, 0.5)
    np.testing.assert_allclose(half - torso, 0.5 * (turned - torso), atol=1e-12)
    assert strike_heading(torso, drift, shift, axes, 0.0) is torso


def _flat(joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
    return np.zeros(int(np.sum(rows)) if rows.dtype == bool else len(rows))


def test_walker_moves_rebuild_the_turned_state() -> None:
    prior = copy.copy(make_prior("anthropomorphic", 30.0, 1.7, likelihood="video")[0])
    prior.step_turn = 1.0
    rng = np.random.default_rng(1)
    state, moves = prior.initial(20, rng), moves_for(prior)
    worst, strikes, turned = 0.0, 0, 0.0
    for _ in range(25):
        before, state = state, prior.step(state, rng)
        struck = ~np.isclose(state.stride_time, before.stride_time + prior.dt)
        strikes += int(np.sum(struck))
        turned = max(turned, float(np.max(np.abs(state.heading - state.psi[:, DOF["torso_up"]])[struck], initial=0)))
        out, _, _ = moves(before, state, np.zeros(state.n), 0.0, 0, _flat, rng)
        worst = max(worst, max(float(np.max(np.abs(getattr(out, f) - getattr(state, f)))) for f in FIELDS))
    assert strikes > 10
    assert turned > 1e-3  # rad: the placements turned the struck walkers
    assert worst < 1e-12
