"""ocp.transcription: one tiny optimal control problem solved by every method against its
analytic answer.

Minimum effort double integrator: x'' = u on 0 <= t <= 1, x(0) = v(0) = 0, x(1) = 1,
v(1) = 0, minimise int u^2 dt. Answer: u = 6 - 12 t, x = 3 t^2 - 2 t^3, cost 12. Its
states are cubics and its effort is linear, so Hermite-Simpson (exact for cubic states,
Simpson's rule exact for the quadratic u^2) reproduces it to solver precision, while
trapezoidal collocation converges at second order in the states and the cost (its effort
only at first order, at the ends of the interval).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp.layout import Layout
from ocp.solve import NLP, Solver, SolverOptions
from ocp.transcription import METHODS, HermiteSimpson, Radau, Trapezoidal, method_from_name


def solve_double_integrator(method, intervals: int):
    """(point times, states (n, 2), effort (n,), cost) of the transcribed problem."""
    n = method.n_points(intervals)
    layout = Layout()
    layout.add("X", (n, 2))
    layout.add("U", (n, 1))
    w, v = layout.symbols()
    X, U = v["X"], v["U"]
    h = 1.0 / intervals
    F = ca.horzcat(X[:, 1], U)
    g = ca.vertcat(ca.vec(method.defects(X, F, h)), X[0, :].T, X[-1, :].T - ca.DM([1.0, 0.0]))
    nlp = NLP(layout, w, ca.MX.sym("p", 0), method.quadrature(U**2, h), g, np.zeros(g.shape[0]),
              np.zeros(g.shape[0]), {"F": F})
    solution = Solver(nlp, SolverOptions(tol=1e-12)).solve(np.zeros(layout.size))
    assert solution.success, solution.status
    values = solution.values
    return method.point_times(intervals), np.asarray(values["X"]), np.asarray(values["U"]).ravel(), \
        solution.cost, np.asarray(values["F"])


def exact(t):
    return np.column_stack([3 * t**2 - 2 * t**3, 6 * t - 6 * t**2]), 6 - 12 * t


def test_hermite_simpson_is_exact_on_cubic_states():
    t, X, U, cost, F = solve_double_integrator(HermiteSimpson(), 4)
    X_true, U_true = exact(t)
    assert cost == pytest.approx(12.0, rel=1e-9)
    np.testing.assert_allclose(X, X_true, atol=1e-9)
    np.testing.assert_allclose(U, U_true, atol=1e-8)
    # its interpolation (cubic Hermite through the nodes) is the exact trajectory in between
    s = np.linspace(0.0, 1.0, 37)
    np.testing.assert_allclose(HermiteSimpson().interpolate(t, X, F, s), exact(s)[0], atol=1e-9)


@pytest.mark.parametrize("degree", [3, 5])
def test_radau_is_exact_on_cubic_states(degree):
    """Radau collocation of degree >= 3 holds cubic states exactly and its quadrature
    (exact to degree 2d - 2) integrates the quadratic effort^2 exactly. The input at the
    very first point enters neither a defect nor the quadrature (Radau points exclude
    the interval start), so only the others are compared."""
    method = Radau(degree)
    t, X, U, cost, F = solve_double_integrator(method, 3)
    X_true, U_true = exact(t)
    assert cost == pytest.approx(12.0, rel=1e-9)
    np.testing.assert_allclose(X, X_true, atol=1e-9)
    np.testing.assert_allclose(U[1:], U_true[1:], atol=1e-8)
    s = np.linspace(0.0, 1.0, 37)
    np.testing.assert_allclose(method.interpolate(t, X, F, s), exact(s)[0], atol=1e-9)


def test_radau_converges_at_order_2d_minus_1_at_the_nodes():
    """Solving the defects of x' = -4 x from x(0) = 1 on [0, 1] (no optimisation) gives
    x(1) with error O(h^(2d-1)) (Radau IIA superconvergence at the nodes)."""
    for degree in (3, 5):
        method = Radau(degree)
        errors = []
        for n in (4, 8):
            points = method.n_points(n)
            X = ca.MX.sym("X", points, 1)
            defects = method.defects(X, -4 * X, 1.0 / n)
            residual = ca.vertcat(X[0] - 1, ca.vec(defects))
            root = ca.rootfinder("r", "newton", ca.Function("f", [X], [residual]))
            values = np.asarray(root(np.ones(points))).ravel()
            errors.append(abs(values[-1] - np.exp(-4.0)))
        order = np.log2(errors[0] / errors[1])
        assert order > 2 * degree - 1 - 0.3, (degree, errors)


def test_trapezoidal_converges_at_second_order():
    errors = {}
    for n in (8, 16, 32):
        t, X, U, cost, F = solve_double_integrator(Trapezoidal(), n)
        X_true, U_true = exact(t)
        errors[n] = (abs(cost - 12.0), np.max(np.abs(X - X_true)), np.max(np.abs(U - U_true)))
        # interpolation is consistent with the method: it passes through the points
        np.testing.assert_allclose(Trapezoidal().interpolate(t, X, F, t[:-1]), X[:-1], atol=1e-12)
    assert errors[32][0] < 0.005 * 12.0
    for coarse, fine in ((8, 16), (16, 32)):
        for k in range(2):
            assert 3.5 < errors[coarse][k] / errors[fine][k] < 4.5, errors
        assert 1.4 < errors[coarse][2] / errors[fine][2] < 2.5, errors


@pytest.mark.parametrize("method", list(METHODS.values()), ids=list(METHODS))
def test_points_and_quadrature_of_each_method(method):
    """Point counts and times; the quadrature integrates t^2 on [0, 1] (1/3) exactly for
    Hermite-Simpson and to O(h^2) for the trapezoidal rule."""
    intervals = 10
    s = method.point_times(intervals)
    assert len(s) == method.n_points(intervals) == method.points_per_interval * intervals + 1
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) > 0)
    L = ca.MX.sym("L", len(s), 1)
    quadrature = ca.Function("quadrature", [L], [method.quadrature(L, 1.0 / intervals)])
    integral = float(quadrature(s[:, None] ** 2))
    # Radau: exact too, up to the rounding of its weights (computed from the roots, ~1e-15 each)
    tolerance = {HermiteSimpson: 1e-15, Radau: 1e-13}.get(type(method), 1 / (6 * intervals**2) + 1e-15)
    assert abs(integral - 1 / 3) <= tolerance


def test_method_from_name():
    assert isinstance(method_from_name("trapezoidal"), Trapezoidal)
    assert isinstance(method_from_name("hermite-simpson"), HermiteSimpson)
    assert method_from_name("radau5") == Radau(5)
    with pytest.raises(ValueError, match="unknown method 'euler'"):
        method_from_name("euler")
