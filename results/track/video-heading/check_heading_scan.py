"""heading_scan: the strike-turn widening of the torso_up row and the lattice multiple-try
Metropolis move leave their target invariant (exact samples stay exact after a move).
Run: python -m pytest results/track/video-heading/check_heading_scan.py (the measurement's own
check; not in the package's suite since session 11: the package does not use heading_scan)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from scipy import stats

from heading_scan import scan_move, strike_rows, widen_strike_rows
from problems.track.priors.state import DOF, WalkerState

BASE, SD, PEAK, WIDTH, BETA = 0.1, 0.3, 0.3, 0.2, 0.7
HALF, STEP = 0.1, 0.05
"""A lattice narrower than the target, so that Z(h) / Z(h') matters: without that acceptance
(every proposal taken) one move narrows exact samples to 0.94 of the target's sd (KS p 3e-8..4e-6, seeds 0-2)."""


def _state(heading: np.ndarray, stance_left: np.ndarray | None = None) -> WalkerState:
    n = len(heading)
    psi = np.zeros((n, len(DOF)))
    psi[:, DOF["torso_up"]] = heading
    return WalkerState(np.zeros((n, 2)), np.zeros((n, 0)), np.zeros(n, bool) if stance_left is None else stance_left,
                       np.zeros((n, 3)), heading.copy(), np.zeros(n), psi, psi.copy(), np.zeros(n), np.zeros(n, bool))


class _Stepper:
    n_q = 1

    @staticmethod
    def contact_x(x: np.ndarray) -> np.ndarray:
        return np.full(len(x), 0.4)  # the body turns about a contact 0.4 m ahead of the origin


def _prior():
    def joints(state: WalkerState) -> np.ndarray:  # one "joint": the heading itself and the origin
        return np.concatenate([state.heading[:, None, None] * np.ones((1, 1, 3)), state.origin[:, None]], axis=1)
    return SimpleNamespace(stepper=_Stepper(), slope=0.0, joints=joints)


def _log_g(joints: np.ndarray, rows: np.ndarray) -> np.ndarray:
    return -0.5 * ((joints[:, 0, 0] - PEAK) / WIDTH) ** 2


def test_scan_move_keeps_exact_samples_of_its_target_exact() -> None:
    rng = np.random.default_rng(0)
    n = 20000
    precision = 1 / SD ** 2 + BETA / WIDTH ** 2  # the target N(BASE, SD^2) g^BETA is Gaussian
    mean, sd = (BASE / SD ** 2 + BETA * PEAK / WIDTH ** 2) / precision, precision ** -0.5
    heading = mean + sd * rng.standard_normal(n)
    state, prior = _state(heading), _prior()
    log_g = _log_g(prior.joints(state), np.arange(n))
    rows = np.arange(n)
    moved, new_g, rate = scan_move(prior, state, rows, np.full(n, BASE), np.full(n, SD), log_g, BETA, _log_g, rng,
                                   half_width=HALF, step=STEP)
    assert rate > 0.3  # it moves
    assert np.mean(moved.heading != heading) == rate
    np.testing.assert_allclose(new_g, _log_g(prior.joints(moved), rows))  # log g of the moved states
    assert stats.kstest(moved.heading, "norm", args=(mean, sd)).pvalue > 1e-3
    assert abs(moved.heading.std() / sd - 1) < 0.02
    # the body turned about the contact: origin + c (f(h) - f(h')), the contact point fixed
    forward = lambda h: np.stack([np.cos(h), np.sin(h), 0 * h], axis=1)  # noqa: E731
    np.testing.assert_allclose(moved.origin + 0.4 * forward(moved.heading), 0.4 * forward(heading), atol=1e-12)
    np.testing.assert_allclose(moved.psi[:, DOF["torso_up"]], moved.heading)


def test_strike_rows_and_widened_torso_row() -> None:
    before = _state(np.zeros(3), np.array([True, False, True]))
    after = _state(np.zeros(3), np.array([False, False, True]))
    rows = strike_rows(before, after)
    np.testing.assert_array_equal(rows, [True, False, False])
    dt, turn = 1 / 30, 0.1
    arrays = {"sigma": np.full((3, len(DOF)), 30.0)}
    out = widen_strike_rows(arrays, rows, turn, dt)
    up = DOF["torso_up"]
    np.testing.assert_allclose(dt * dt * out["sigma"][:, up], [np.hypot(dt * dt * 30, turn), dt * dt * 30, dt * dt * 30])
    assert np.all(out["sigma"][:, :up] == 30.0) and arrays["sigma"][0, up] == 30.0  # others and the input unchanged
