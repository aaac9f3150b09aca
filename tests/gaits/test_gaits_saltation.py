"""The hybrid simulation's sensitivities and event detection on a system solved in closed
form: one mass against a stop, pushed by a force that grows with a clock coordinate.

State x = (q1, q2, v1, v2): q1 (m) the mass's distance from the stop (limit q1 >= 0,
plastic: reaching it removes the velocity into it), q2 a clock (q2'' = 0, v2 = s its
rate); unit masses; the mass's acceleration is q1'' = -c + k q2 while free, 0 while held.
From q1 = h > 0 moving towards the stop while the force pushes into it, the mass reaches
the stop at t1 and sticks (the vector field switches from (v1, F, s, 0) to (0, 0, s, 0):
saltation diag(0, 1, 0, 1)), is released when the force changes sign at
t_r = (c/k - q2(0)) / s (the constraint force crosses zero: the vector field is
continuous there), then q1(T) = k s (T - t_r)^3 / 6, v1(T) = k s (T - t_r)^2 / 2,
independent of (h, v1(0)). So d x(T) / d x(0) is known in closed form.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dynamics import tmt
from ocp.hybrid_events import LIMIT_EVENT_SLACK, HybridEvents
from ocp.simulate import simulate

C, K = 1.0, 2.0


class StopAndClock:
    """The model above in the ``ocp.hybrid_events.HybridModel`` interface (its guard,
    10 + q2, never reaches zero)."""

    n_q = 2
    n_limits = 1
    limit_names = ("stop",)
    limit_rows = np.array([[1.0, 0.0]])

    def __init__(self) -> None:
        x, p, active = ca.SX.sym("x", 4), ca.SX.sym("p", 0), ca.SX.sym("active", 1)
        u, ud = x[:2], x[2:]
        mass, force, rows = ca.SX.eye(2), ca.vertcat(-C + K * u[1], 0), ca.DM(self.limit_rows)
        uddot, tau = tmt.limit_constrained_accelerations(mass, force, rows, active)
        self.ode_limited = ca.Function("ode_limited", [x, p, active], [ca.vertcat(ud, uddot), tau])
        self.limit_stop = ca.Function(
            "limit_stop", [x, active], [ca.vertcat(u, tmt.remove_velocity_into_limits(mass, rows, active, ud))])
        self.limit_values = ca.Function("limit_values", [x], [rows @ u])
        self.heel_strike = ca.Function("heel_strike", [x], [10 + u[1], ca.SX(1)])
        self.impact = ca.Function("impact", [x, p], [x])
        self.origin_shift = ca.Function("origin_shift", [x], [ca.SX(0)])


def closed_form_jacobian(x0: np.ndarray, T: float) -> np.ndarray:
    """d x(T) / d x(0) for a start that sticks before the release (module docstring)."""
    q20, s = x0[1], x0[3]
    t_r = (C / K - q20) / s
    tau = T - t_r
    jac = np.zeros((4, 4))
    jac[0, 1], jac[0, 3] = K * tau ** 2 / 2, K * tau ** 3 / 6 + K * tau ** 2 * t_r / 2
    jac[1, 1], jac[1, 3] = 1.0, T
    jac[2, 1], jac[2, 3] = K * tau, K * tau ** 2 / 2 + K * tau * t_r
    jac[3, 3] = 1.0
    return jac


def test_stick_then_release_sensitivity_is_the_closed_form():
    """Through a plastic stop that sticks (vector-field switch) and the release (the
    constraint force crossing zero) the sensitivity equals the closed form to 1e-8, and
    the end state equals the closed-form motion."""
    model = StopAndClock()
    x0, T = np.array([0.05, 0.0, -0.3, 1.0]), 0.9
    trajectory = simulate(model, x0, np.zeros(0), T, sensitivity=True)
    assert [e.kind for e in trajectory.events] == ["limit:stop", "release:stop"]
    t_r = (C / K - x0[1]) / x0[3]
    assert trajectory.events[1].time == pytest.approx(t_r, abs=1e-9)
    tau = T - t_r
    expected = np.array([K * tau ** 3 / 6, x0[1] + T, K * tau ** 2 / 2, x0[3]])
    assert np.abs(trajectory.states[-1] - expected).max() < 1e-9
    assert np.abs(trajectory.sensitivity - closed_form_jacobian(x0, T)).max() < 1e-8


def test_saltation_at_the_sticking_stop_is_diag_0101():
    """The saltation matrix Xi = DR + (f+ - DR f-) grad(g)^T / (grad(g)^T f-) of the stop
    that sticks is diag(0, 1, 0, 1): DR = diag(1, 1, 0, 1), f+ - DR f- = (-v1, 0, 0, 0),
    grad(g) = (1, 0, 0, 0)."""
    model = StopAndClock()
    hybrid = HybridEvents(model, np.zeros(0), True)
    x_minus = np.array([0.0, 0.1, -0.4, 1.0])
    f_minus, gradient = hybrid.rhs(x_minus), hybrid.event_gradient(1, x_minus)
    hybrid.active[0] = 1.0
    x_plus = hybrid.settle_limits(x_minus)
    assert hybrid.active[0] == 1.0 and x_plus[2] == 0.0
    DR = hybrid.reset_jacobian(x_minus, impact=False)
    xi = DR + np.outer(hybrid.rhs(x_plus) - DR @ f_minus, gradient) / (gradient @ f_minus)
    assert np.abs(xi - np.diag([0.0, 1.0, 0.0, 1.0])).max() < 1e-12


def test_a_shallow_dip_into_the_stop_is_not_stepped_over():
    """The mass drifts towards the stop at 1 mm/s while pushed away: it dips 1e-7 m into
    the stop for ~1 ms. The integrator's steps are much longer, so a sign check at step
    ends misses it; the stop at the local minimum of q1 finds it: the limit event at the
    closed-form crossing time of the event function q1 + LIMIT_EVENT_SLACK (first root of
    h + slack + v t + t^2/2 + t^3/3), velocity removed, and the mass not held (the force
    pulls away): it never goes further into the stop."""
    model = StopAndClock()
    h, v = 4e-7, -1e-3
    x0 = np.array([h, 1.0, v, 1.0])                     # q1'' = 1 + 2 t > 0
    trajectory = simulate(model, x0, np.zeros(0), 1.0)
    assert [e.kind for e in trajectory.events] == ["limit:stop"]
    roots = np.roots([1 / 3, 1 / 2, v, h + LIMIT_EVENT_SLACK])
    t1 = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    event = trajectory.events[0]
    assert event.time == pytest.approx(t1, abs=1e-9)
    assert event.x_plus[2] == 0.0 and event.x_minus[2] < -4e-4
    assert trajectory.states[:, 0].min() > -LIMIT_EVENT_SLACK - 1e-15


def test_a_limit_left_on_its_boundary_by_rounding_can_still_be_reached():
    """A released limit sits on its boundary, rounding may leave a_j^T u - b_j at -1e-17:
    its event function must still be above zero there (so moving into the limit is a
    downward crossing) and cross zero within LIMIT_EVENT_SLACK inside it."""
    hybrid = HybridEvents(StopAndClock(), np.zeros(0), True)
    assert hybrid.active[0] == 0
    assert hybrid.event_value(np.array([-1e-17, 0.0, -1e-3, 1.0]), 1) > 0
    assert hybrid.event_value(np.array([-2 * LIMIT_EVENT_SLACK, 0.0, -1e-3, 1.0]), 1) < 0


class ScuffingGuard(StopAndClock):
    """StopAndClock whose heel-strike guard is q1 - GUARD_HEIGHT (armed): the mass is a
    foot and the guard the ground 1 mm above the stop."""

    GUARD_HEIGHT = 1e-3

    def __init__(self) -> None:
        super().__init__()
        x = ca.SX.sym("x", 4)
        self.heel_strike = ca.Function("heel_strike", [x], [x[0] - self.GUARD_HEIGHT, ca.SX(1)])


def test_a_foot_scuffing_the_ground_inside_one_step_is_a_heel_strike():
    """The guard dips 1e-7 below zero for ~1 ms while armed (as the shallow dip above, 1 mm
    higher): the simulation ends on that heel strike at the guard's closed-form crossing
    time, instead of stepping over it."""
    model = ScuffingGuard()
    h, v = ScuffingGuard.GUARD_HEIGHT + 4e-7, -1e-3
    trajectory = simulate(model, np.array([h, 1.0, v, 1.0]), np.zeros(0), 1.0, max_impacts=1)
    assert [e.kind for e in trajectory.events] == ["heel_strike"] and trajectory.stopped == "impacts"
    roots = np.roots([1 / 3, 1 / 2, v, h - ScuffingGuard.GUARD_HEIGHT])
    t1 = min(r.real for r in roots if abs(r.imag) < 1e-12 and r.real > 0)
    assert trajectory.events[0].time == pytest.approx(t1, abs=1e-9)
