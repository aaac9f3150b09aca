"""TMT equations of motion against independently derived Euler-Lagrange equations.

The Euler-Lagrange side is built here from a Lagrangian L = T - V (CasADi derivatives)
plus non-conservative generalized forces written down from the SPEC's torque laws; the
TMT side is the package's generic implementation. They must agree to 1e-10 at random
states for a double pendulum and for both walkers.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dynamics import tmt
from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedParams, KneedWalker

RNG = np.random.default_rng(20261213)
TOL = 1e-10


def euler_lagrange_accelerations(L: ca.SX, u: ca.SX, ud: ca.SX, q_nc: ca.SX) -> ca.SX:
    """uddot from d/dt dL/dudot - dL/du = Q_nc, expanded with CasADi derivatives."""
    p = ca.gradient(L, ud)
    mass = ca.jacobian(p, ud)
    rhs = ca.gradient(L, u) - ca.jacobian(p, u) @ ud + q_nc
    return ca.solve(mass, rhs)


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


# ---------------------------------------------------------------- double pendulum
def double_pendulum_tmt(m1, m2, l1, l2, I1, I2, g):
    """Two rods hinged in series at the origin, angles from the downward vertical."""
    u, ud = ca.SX.sym("u", 2), ca.SX.sym("ud", 2)
    c1 = 0.5 * l1 * ca.vertcat(ca.sin(u[0]), -ca.cos(u[0]))
    joint = l1 * ca.vertcat(ca.sin(u[0]), -ca.cos(u[0]))
    c2 = joint + 0.5 * l2 * ca.vertcat(ca.sin(u[1]), -ca.cos(u[1]))
    z = ca.vertcat(c1, u[0], c2, u[1])
    mass = ca.diag(ca.DM([m1, m1, I1, m2, m2, I2]))
    force = ca.DM([0, -m1 * g, 0, 0, -m2 * g, 0])
    eom = tmt.equations_of_motion(z, u, ud, mass, force)
    return u, ud, ca.solve(eom.mass_matrix, eom.force)


def double_pendulum_lagrangian(u, ud, m1, m2, l1, l2, I1, I2, g):
    """Textbook Lagrangian of the same double pendulum, written out by hand."""
    a1, a2 = u[0], u[1]
    w1, w2 = ud[0], ud[1]
    v1sq = (0.5 * l1 * w1) ** 2
    v2sq = (l1 * w1) ** 2 + (0.5 * l2 * w2) ** 2 + l1 * l2 * w1 * w2 * ca.cos(a1 - a2)
    T = 0.5 * m1 * v1sq + 0.5 * m2 * v2sq + 0.5 * I1 * w1**2 + 0.5 * I2 * w2**2
    V = -m1 * g * 0.5 * l1 * ca.cos(a1) - m2 * g * (l1 * ca.cos(a1) + 0.5 * l2 * ca.cos(a2))
    return T - V


def test_double_pendulum_tmt_matches_euler_lagrange():
    params = (1.3, 0.7, 0.9, 1.1, 0.08, 0.05, 9.81)
    u, ud, acc = double_pendulum_tmt(*params)
    L = double_pendulum_lagrangian(u, ud, *params)
    acc_el = euler_lagrange_accelerations(L, u, ud, ca.SX.zeros(2))
    f = ca.Function("f", [u, ud], [acc, acc_el])
    for _ in range(50):
        a, b = f(RNG.uniform(-np.pi, np.pi, 2), RNG.uniform(-5, 5, 2))
        assert relative_error(np.asarray(a), np.asarray(b)) < TOL


def test_constrained_tmt_pendulum_matches_angle_form():
    """(2.40): a point mass in Cartesian coordinates held on a circle by e(u) = |u|^2 - l^2."""
    m, l, g = 2.0, 1.5, 9.81
    u, ud = ca.SX.sym("u", 2), ca.SX.sym("ud", 2)
    eom = tmt.equations_of_motion(u, u, ud, m * ca.DM.eye(2), ca.DM([0, -m * g]))
    acc, lam = tmt.constrained_accelerations(eom, ca.sumsqr(u) - l**2, u, ud)
    f = ca.Function("f", [u, ud], [acc, lam])
    for _ in range(20):
        theta, omega = RNG.uniform(-3, 3), RNG.uniform(-4, 4)
        pos = l * np.array([np.sin(theta), -np.cos(theta)])
        vel = l * omega * np.array([np.cos(theta), np.sin(theta)])
        a, lam_value = f(pos, vel)
        alpha = -g / l * np.sin(theta)
        expected = l * alpha * np.array([np.cos(theta), np.sin(theta)]) - l * omega**2 * np.array(
            [np.sin(theta), -np.cos(theta)]
        )
        assert np.allclose(np.asarray(a).ravel(), expected, atol=1e-12, rtol=1e-12)
        # (2.40) puts E^T lambda on the left, so the constraint force is -2 lambda u: a pull
        # towards the centre of magnitude 2 lambda l, the rod tension m (g cos theta + l omega^2)
        tension = 2 * float(lam_value) * l
        assert tension == pytest.approx(m * (g * np.cos(theta) + l * omega**2), rel=1e-12)


# ---------------------------------------------------------------- walkers
def lagrangian_from_parts(model, x, p, gravity, elastic):
    """L = sum 1/2 m v^2 + 1/2 I w^2 + sum m g.c - elastic, from the part kinematics."""
    z, zdot = model.parts_state(x)
    T, V = 0, 0
    for i, part in enumerate(model.parts):
        v = zdot[3 * i : 3 * i + 2]
        T += 0.5 * part.mass * ca.dot(v, v) + 0.5 * part.inertia * zdot[3 * i + 2] ** 2
        V -= part.mass * (gravity[0] * z[3 * i] + gravity[1] * z[3 * i + 1])
    return T - V - elastic


def aw_spec_combined_body_accelerations(prm: AnthropomorphicParams, u, ud, kappa):
    """The SPEC §2 formulation: combined stance body, z(u) of (3.2), M = diag(m1,m1,I1,ml,ml,Il)."""
    L, C, R = prm.leg_length, prm.leg_com, prm.foot_radius
    ml, mt, Il, It = prm.leg_mass, prm.torso_mass, prm.leg_inertia, prm.torso_inertia
    m1 = ml + mt
    C1 = (C * ml + L * mt) / (ml + mt)
    I1 = Il + It + (C1 - C) ** 2 * ml + (L - C1) ** 2 * mt
    p1, p2 = u[0], u[1]
    z = ca.vertcat(
        -R * p1 - (C1 - R) * ca.sin(p1), R + (C1 - R) * ca.cos(p1), p1,
        -R * p1 - (L - R) * ca.sin(p1) + (L - C) * ca.sin(p2), R + (L - R) * ca.cos(p1) - (L - C) * ca.cos(p2), p2,
    )
    masses = [m1, m1, I1, ml, ml, Il]
    zdot = ca.jtimes(z, u, ud)
    g = prm.gravity
    gx, gy = -g * np.sin(prm.slope), -g * np.cos(prm.slope)
    T = 0.5 * ca.dot(zdot, ca.diag(ca.DM(masses)) @ zdot)
    V = -(m1 * (gx * z[0] + gy * z[1]) + ml * (gx * z[3] + gy * z[4])) + 0.5 * kappa * (p1 - p2) ** 2
    return euler_lagrange_accelerations(T - V, u, ud, ca.SX.zeros(2))


@pytest.mark.parametrize(
    "prm",
    [AnthropomorphicParams(), AnthropomorphicParams(slope=np.radians(4.3), foot_radius=0.0),
     AnthropomorphicParams(slope=-0.05, gravity=1.0, leg_com=0.3)],
    ids=["kuo", "point-feet-uphill", "downhill-g1"],
)
def test_anthropomorphic_tmt_matches_euler_lagrange(prm):
    model = AnthropomorphicWalker(prm)
    x, p = ca.SX.sym("x", 4), ca.SX.sym("p", 2)
    u = x[:2]
    acc_tmt = model.ode(x, p)[2:]
    # Lagrangian from the model's parts (three bodies), and from SPEC (3.2) combined body
    elastic = 0.5 * p[0] * (u[0] - u[1]) ** 2
    L = lagrangian_from_parts(model, x, p, model.gravity, elastic)
    us, uds = ca.SX.sym("us", 2), ca.SX.sym("uds", 2)
    L_u = ca.substitute(L, x, ca.vertcat(us, uds))
    acc_el = euler_lagrange_accelerations(L_u, us, uds, ca.SX.zeros(2))
    acc_el = ca.substitute(acc_el, ca.vertcat(us, uds), x)
    acc_spec = ca.substitute(aw_spec_combined_body_accelerations(prm, us, uds, p[0]), ca.vertcat(us, uds), x)
    f = ca.Function("f", [x, p], [acc_tmt, acc_el, acc_spec])
    for _ in range(50):
        xv = np.concatenate([RNG.uniform(-0.6, 0.6, 2), RNG.uniform(-3, 3, 2)])
        pv = np.array([RNG.uniform(0, 3), RNG.uniform(0, 0.3)])
        a, b, c = (np.asarray(v) for v in f(xv, pv))
        assert relative_error(a, b) < TOL
        assert relative_error(a, c) < TOL


def kw_nonconservative_forces(u, ud, p):
    """Knee dampers (Rayleigh function) and the torso controller, from SPEC §3."""
    kK1, dK1, kK2, dK2, phi0K2, kH, kTo, phi0To, dTo = (p[i] for i in range(9))
    rayleigh = 0.5 * dK1 * (ud[1] - ud[2]) ** 2 + 0.5 * dK2 * (ud[3] - ud[4]) ** 2
    tau_torso = -kTo * (u[0] - phi0To) - dTo * ud[0]
    return -ca.gradient(rayleigh, ud) + tau_torso * ca.DM([1, -1, 0, 0, 0])


@pytest.mark.parametrize(
    "prm", [KneedParams(), KneedParams(slope=np.radians(-4.3), shank_com_offset=0.05, foot_eccentricity=0.0)],
    ids=["thesis", "downhill-variant"],
)
def test_kneed_tmt_matches_euler_lagrange(prm):
    model = KneedWalker(prm)
    x, p = ca.SX.sym("x", 10), ca.SX.sym("p", 10)
    u, ud = x[:5], x[5:]
    kK1, kK2, phi0K2, kH = p[0], p[2], p[4], p[5]
    elastic = 0.5 * (kK1 * (u[1] - u[2]) ** 2 + kH * (u[1] - u[3]) ** 2 + kK2 * (u[3] - u[4] - phi0K2) ** 2)
    L = lagrangian_from_parts(model, x, p, model.gravity, elastic)
    us, uds = ca.SX.sym("us", 5), ca.SX.sym("uds", 5)
    sub = lambda e: ca.substitute(e, x, ca.vertcat(us, uds))  # noqa: E731
    acc_el = euler_lagrange_accelerations(sub(L), us, uds, sub(kw_nonconservative_forces(u, ud, p)))
    acc_el = ca.substitute(acc_el, ca.vertcat(us, uds), x)
    f = ca.Function("f", [x, p], [model.ode(x, p)[5:], acc_el])
    for _ in range(50):
        xv = np.concatenate([RNG.uniform(-0.6, 0.6, 5), RNG.uniform(-3, 3, 5)])
        pv = RNG.uniform(0, 2, 10)
        a, b = (np.asarray(v) for v in f(xv, pv))
        assert relative_error(a, b) < TOL
