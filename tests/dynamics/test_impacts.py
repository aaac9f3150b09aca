"""Impulse-momentum checks of the heel-strike maps and of the knee-limit stop (4.6)."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedParams, KneedWalker

RNG = np.random.default_rng(7)


def angular_momentum(model, x, point):
    """Whole-system angular momentum about a fixed point (slope frame), per unit mass."""
    z, zdot = (np.asarray(v).ravel() for v in model.parts_state(x))
    total = 0.0
    for i, part in enumerate(model.parts):
        r = z[3 * i : 3 * i + 2] - point
        v = zdot[3 * i : 3 * i + 2]
        total += part.mass * (r[0] * v[1] - r[1] * v[0]) + part.inertia * zdot[3 * i + 2]
    return total


def linear_momentum(model, x):
    z, zdot = (np.asarray(v).ravel() for v in model.parts_state(x))
    return sum(part.mass * zdot[3 * i : 3 * i + 2] for i, part in enumerate(model.parts))


def contact_points(model, x_minus):
    """New contact point in the pre- and post-impact frames (the post frame is shifted)."""
    names = model.point_names
    before = np.asarray(model.points(x_minus))[:, names.index("swing_contact")]
    after = before - np.array([float(model.origin_shift(x_minus)), 0.0])
    return before, after


def aw_heel_strike_state(model):
    phi = -RNG.uniform(0.1, 0.4)
    return np.array([phi, -phi, RNG.uniform(-2, -0.5), RNG.uniform(-1, 2)])


def kw_heel_strike_state(model):
    """A random pose with the swing foot on the ground ahead of the stance foot."""
    from scipy.optimize import brentq

    while True:
        u = np.zeros(5)
        u[0] = RNG.uniform(-0.2, 0.2)
        u[1] = -RNG.uniform(0.2, 0.45)
        u[2] = u[1] - RNG.uniform(0.0, 0.3)
        knee_bend = RNG.uniform(0.0, 0.2)

        def height(phi_thigh):
            v = u.copy()
            v[3], v[4] = phi_thigh, phi_thigh - knee_bend
            return float(model.heel_strike(np.concatenate([v, np.zeros(5)]))[0])

        grid = np.linspace(0.0, 1.2, 25)
        signs = np.sign([height(g) for g in grid])
        changes = np.nonzero((signs[:-1] < 0) & (signs[1:] > 0))[0]
        if len(changes):
            u[3] = brentq(height, grid[changes[0]], grid[changes[0] + 1], xtol=1e-15)
            u[4] = u[3] - knee_bend
            return np.concatenate([u, RNG.uniform(-2, 2, 5)])


CASES = [
    ("aw-point-feet", lambda: AnthropomorphicWalker(AnthropomorphicParams(foot_radius=0.0)), aw_heel_strike_state),
    ("aw-round-feet", lambda: AnthropomorphicWalker(), aw_heel_strike_state),
    ("aw-uphill", lambda: AnthropomorphicWalker(AnthropomorphicParams(slope=0.07)), aw_heel_strike_state),
    ("kw", lambda: KneedWalker(), kw_heel_strike_state),
    ("kw-point-feet", lambda: KneedWalker(KneedParams(foot_radius=0.0, foot_eccentricity=0.0)), kw_heel_strike_state),
]


@pytest.mark.parametrize("name,make,state", CASES, ids=[c[0] for c in CASES])
def test_heel_strike_conserves_angular_momentum_about_new_contact(name, make, state):
    """With no toe-off, the only impulse acts at the new contact point, so the whole
    system's angular momentum about that point is conserved (point and round feet)."""
    model = make()
    p = np.zeros(len(model.control_names))
    for _ in range(20):
        x_minus = state(model)
        assert abs(float(model.heel_strike(x_minus)[0])) < 1e-9
        x_plus = np.asarray(model.impact(x_minus, p)).ravel()
        before, after = contact_points(model, x_minus)
        h_minus = angular_momentum(model, x_minus, before)
        h_plus = angular_momentum(model, x_plus, after)
        assert h_plus == pytest.approx(h_minus, abs=1e-12 * max(1.0, abs(h_minus)))


@pytest.mark.parametrize("name,make,state", CASES, ids=[c[0] for c in CASES])
def test_toe_off_changes_angular_momentum_by_its_moment(name, make, state):
    """With a toe-off impulse J applied at point a, H about the new contact point P changes by
    (a - P) x J, and the new stance foot leaves with zero contact-point velocity."""
    model = make()
    iota = 0.2
    p = np.zeros(len(model.control_names))
    p[model.control_names.index("iota")] = iota
    p0 = np.zeros_like(p)
    for _ in range(10):
        x_minus = state(model)
        x_plus = np.asarray(model.impact(x_minus, p)).ravel()
        before, after = contact_points(model, x_minus)
        dh = angular_momentum(model, x_plus, after) - angular_momentum(model, np.asarray(model.impact(x_minus, p0)).ravel(), after)
        point, direction = toe_off_line(model, x_minus)
        lever = point - before
        expected = iota * (lever[0] * direction[1] - lever[1] * direction[0])
        assert dh == pytest.approx(expected, abs=1e-12)


def toe_off_line(model, x):
    """Where and along which unit direction each model's toe-off impulse acts (SPEC/docs)."""
    pts = np.asarray(model.points(x))
    names = model.point_names
    if model.name == "anthropomorphic":
        phi1 = x[0]
        direction = np.array([-np.sin(phi1), np.cos(phi1)])
        return pts[:, names.index("stance_foot")], direction
    contact = pts[:, names.index("stance_contact")]
    d = pts[:, names.index("hip")] - contact
    return contact, d / np.linalg.norm(d)


def test_heel_strike_relabels_legs():
    model = KneedWalker()
    x = kw_heel_strike_state(model)
    x_plus = np.asarray(model.impact(x, np.zeros(10))).ravel()
    assert np.allclose(x_plus[:5], x[[0, 3, 4, 1, 2]])
    aw = AnthropomorphicWalker()
    xa = aw_heel_strike_state(aw)
    assert np.allclose(np.asarray(aw.impact(xa, [0, 0])).ravel()[:2], xa[[1, 0]])


def test_knee_limit_stop_removes_velocity_into_limit():
    """(4.6): afterwards the velocity into each flagged limit is zero, and the generalized
    momentum changed only along the limit normals (an impulsive stop at the kneecap)."""
    model = KneedWalker()
    A = model.limit_rows
    for flags in ([1, 0], [0, 1], [1, 1]):
        for _ in range(10):
            x = np.concatenate([RNG.uniform(-0.5, 0.5, 5), RNG.uniform(-3, 3, 5)])
            x_plus = np.asarray(model.limit_stop(x, flags)).ravel()
            assert np.allclose(x_plus[:5], x[:5])
            flagged = np.array(flags) > 0
            assert np.allclose(A[flagged] @ x_plus[5:], 0.0, atol=1e-12)
            M = np.asarray(model.dynamics(x, np.zeros(10))[0])
            dp = M @ (x_plus[5:] - x[5:])
            coeffs, *_ = np.linalg.lstsq(A[flagged].T, dp, rcond=None)
            assert np.allclose(A[flagged].T @ coeffs, dp, atol=1e-12)
            # kinetic energy never increases at a stop
            ke = lambda s: 0.5 * s[5:] @ M @ s[5:]  # noqa: E731
            assert ke(x_plus) <= ke(x) + 1e-12


def test_limit_constrained_accelerations_hold_the_limit():
    """(4.8): with a limit active, a_j^T uddot = 0 and tau_v enters along a_j."""
    model = KneedWalker()
    A = model.limit_rows
    for _ in range(10):
        x = np.concatenate([RNG.uniform(-0.5, 0.5, 5), RNG.uniform(-3, 3, 5)])
        p = RNG.uniform(0, 2, 10)
        xdot, tau = (np.asarray(v).ravel() for v in model.ode_limited(x, p, [1, 0]))
        free = np.asarray(model.ode(x, p)).ravel()
        assert abs(A[0] @ xdot[5:]) < 1e-11
        assert tau[1] == 0.0
        M, F = (np.asarray(v) for v in model.dynamics(x, p))
        assert np.allclose(M @ xdot[5:], F.ravel() + A[0] * tau[0], atol=1e-10)
        assert np.allclose(np.asarray(model.ode_limited(x, p, [0, 0])[0]).ravel(), free, atol=1e-12)
