"""The assembled Hessian of a smoothing stage against CasADi's own on tiny cases, and the
banded assembly against a dense one (issue 12 item 6: the speed work must not change the
energy or its derivatives)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
import scipy.sparse as sp

from dynamics.body3d import Body3D
from dynamics.body3d.params import BodyParams
from problems.smooth.energy import sequence_energy
from problems.smooth.hessian import N_THETA, HessianAssembly, Jacobian, window_functions
from problems.smooth.stage import Stage, newton_decrement
from problems.smooth.foot_terms import FootTerms
from problems.smooth.weights import ContactConstants, Weights

UP = np.array([0.0, 0.0, 1.0])
NAMES = ("pelvis", "l_knee", "r_ankle", "l_toe")
THETA = np.array([0.02, -0.01, 0.0, 0.01, 0.02, 2.3, 0.7, 0.7])
DYNAMIC = ("root", "torque_smooth")


@pytest.fixture(scope="module")
def body() -> Body3D:
    return Body3D(BodyParams(1.7, 70.0, "male"))


def _casadi_terms(stage: Stage):
    xs, ps = ca.MX.sym("x", stage.n_x), ca.MX.sym("p", stage.n_p)
    return xs, ps, sequence_energy(stage.fns, *stage._split(xs, ps))


def _relative_error(H: np.ndarray, reference: np.ndarray) -> float:
    return float(np.abs(H - reference).max() / np.abs(reference).max())


@pytest.fixture(scope="module")
def stage(body) -> Stage:
    """A Gauss-Newton stage of 5 frames on 2 threads (without the exact blocks: no certificate)."""
    return Stage(body, NAMES, UP, 5, 30.0, Weights(), contact_segments=("l_foot", "r_foot"), threads=2,
                 certify=False, polish=None)


def test_gauss_newton_hessian_is_casadis(body, stage, window_case):
    """Gauss-Newton: CasADi's exact Hessian of every term but E_root + E_smooth, plus
    J^T J of the stacked residual r (1/2 |r|^2 = E_root + E_smooth) by CasADi's Jacobian;
    the blocks on 2 threads are those on one, bit for bit."""
    T = stage.T
    x, p = window_case(stage, body, THETA)
    xs, ps, terms = _casadi_terms(stage)
    rest = sum(v for k, v in terms.items() if k not in DYNAMIC)
    Q = ca.reshape(xs[: T * body.n_q], body.n_q, T)
    _, tau_s, _, rf, rt, _ = stage.fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], xs[T * body.n_q:])
    w8, m = stage.weights, body.total_mass
    r = ca.vertcat(ca.vec(tau_s[:, 1:] - tau_s[:, :-1]), ca.vec(rf) / (m * w8.sigma_rf), ca.vec(rt) / (m * w8.sigma_rtau))
    check = ca.Function("check", [xs, ps], [0.5 * ca.sumsqr(r) - sum(terms[k] for k in DYNAMIC)])
    assert abs(float(check(x, p))) <= 1e-9 * sum(float(ca.Function("e", [xs, ps], [terms[k]])(x, p)) for k in DYNAMIC)
    Jr = ca.jacobian(r, xs)
    reference = np.asarray(ca.Function("h", [xs, ps], [ca.hessian(rest, xs)[0] + ca.mtimes(Jr.T, Jr)])(x, p))
    H = stage.hessian_dense(x, p)
    assert _relative_error(H, reference) <= 1e-10
    serial = Jacobian(window_functions(stage.fns, body.n_q, body.n_v, len(NAMES), exact=False), T - 2, threads=1)
    X = x[: T * body.n_q].reshape(T, body.n_q)
    windows = (X[:-2], X[1:-1], X[2:], x[T * body.n_q:])
    assert stage.threads == 2
    assert all(np.array_equal(a, b) for a, b in zip(serial(*windows), stage._dyn_j(*windows)))


def test_assembled_gradient_is_casadis(body, stage, window_case):
    """The gradient and value the stage gives IPOPT (assembled from the per-window blocks it
    shares with the Hessian: :mod:`problems.smooth.blocks`) against CasADi's reverse mode of
    the whole energy, on this module's stage (no support or foot terms) and on a pelvis-relative
    one with the foot terms and the tilt prior (every term of the energy nonzero)."""
    relative = Stage(body, NAMES, UP, 5, 30.0, Weights(a_support=100.0, sigma_tilt=0.01), root_relative=True,
                     contact=ContactConstants(foot=FootTerms()), contact_segments=("l_foot", "r_foot"), threads=1,
                     tilt_prior=(0.01, -0.02), certify=False, polish=None)
    for st in (stage, relative):
        x, p = window_case(st, body, THETA, seed=5)
        xs, ps, terms = _casadi_terms(st)
        zero = {k for k, v in terms.items() if float(ca.Function("e", [xs, ps], [v])(x, p)) == 0}
        assert zero == ({"support", "foot", "force_smooth"} if st is stage else set())
        f = sum(terms.values())
        value, gradient = (np.asarray(v).ravel() for v in ca.Function("g", [xs, ps], [f, ca.gradient(f, xs)])(x, p))
        f_stage, g_stage = st.value_and_gradient(x, p)
        assert f_stage == pytest.approx(float(value[0]), rel=1e-13)
        assert np.abs(g_stage - gradient).max() <= 1e-12 * np.abs(gradient).max()


def test_a_lagged_stage_has_the_exact_gradient_and_holds_its_hessian(body, window_case):
    """hessian_lag 2 (a speed option): the gradient without the Jacobian (blocks.ReverseGradient:
    reverse mode per window) against CasADi's reverse mode of the whole energy, every term
    nonzero; IPOPT's Hessian callback gives the Hessian of its 1st, 3rd, ... call in between."""
    st = Stage(body, NAMES, UP, 5, 30.0, Weights(a_support=100.0, sigma_tilt=0.01), root_relative=True,
               contact=ContactConstants(foot=FootTerms()), contact_segments=("l_foot", "r_foot"), threads=1,
               tilt_prior=(0.01, -0.02), certify=False, polish=None, hessian_lag=2)
    x, p = window_case(st, body, THETA, seed=5)
    xs, ps, terms = _casadi_terms(st)
    f = sum(terms.values())
    value, gradient = (np.asarray(v).ravel() for v in ca.Function("g", [xs, ps], [f, ca.gradient(f, xs)])(x, p))
    f_stage, g_stage = st.value_and_gradient(x, p)
    assert f_stage == pytest.approx(float(value[0]), rel=1e-13)
    assert np.abs(g_stage - gradient).max() <= 1e-12 * np.abs(gradient).max()
    x2, _ = window_case(st, body, THETA, seed=6)
    upper = {k: st.hessian_nonzeros(xk, p).copy() for k, xk in (("x", x), ("x2", x2))}
    assert not np.array_equal(upper["x"], upper["x2"])
    given = [np.asarray(ca.DM(st._hessian(xk, p, 1.0, ca.DM(0, 1))).nonzeros()) for xk in (x, x2, x2)]
    assert np.array_equal(given[0], upper["x"]) and np.array_equal(given[1], upper["x"])
    assert np.array_equal(given[2], upper["x2"])


def test_remaining_decrease_is_the_dense_newton_decrement(body, stage, window_case, monkeypatch):
    """g^T H^-1 g / 2 over the unknowns off their bounds, by a dense solve (this random case's
    H is indefinite, its data term far from its minimum, and the decrement positive); the
    decrement's inertia flag on it and on H shifted to be definite; a negative decrement
    (the model unbounded below along the step) is reported as inf, not as converged."""
    x, p = window_case(stage, body, THETA, seed=3)
    lower, upper = stage.bounds(THETA - 0.1, THETA + 0.1)
    knee = stage.body.coordinates.q_index("l_knee")
    x[knee] = lower[knee]                      # one unknown on its bound
    _, g = stage.value_and_gradient(x, p)
    held = ((x <= lower + 1e-9) & (g > 0)) | ((x >= upper - 1e-9) & (g < 0))
    free = np.flatnonzero(~held)
    H = stage.hessian_dense(x, p)[np.ix_(free, free)]
    H += np.eye(len(free)) * 1e-12 * np.abs(np.diag(H)).max()
    expected = 0.5 * g[free] @ np.linalg.solve(H, g[free])
    value, indefinite = newton_decrement(sp.csc_matrix(H), g[free])
    assert value == pytest.approx(expected, rel=1e-9)
    assert indefinite and np.linalg.eigvalsh(H).min() < 0
    assert stage.remaining_decrease(x, p, lower, upper) == pytest.approx(expected, rel=1e-9)
    shifted = H + np.eye(len(free)) * 2 * abs(np.linalg.eigvalsh(H).min())
    value, indefinite = newton_decrement(sp.csc_matrix(shifted), g[free])
    assert value == pytest.approx(0.5 * g[free] @ np.linalg.solve(shifted, g[free]), rel=1e-9)
    assert not indefinite
    value, _ = newton_decrement(sp.csc_matrix(-shifted), g[free])
    assert value < 0
    monkeypatch.setattr("problems.smooth.stage.newton_decrement", lambda H, rhs: (value, True))
    assert stage.remaining_decrease(x, p, lower, upper) == math.inf


def _dense_windows(a: HessianAssembly, H: np.ndarray, values: np.ndarray, width: int, cross: bool) -> None:
    """The plain scatter of window blocks into a dense symmetric matrix (reference)."""
    n, T = a.n_q, a.T
    for t in range(values.shape[0]):
        rows = np.r_[np.arange(t * n, (t + width) * n), T * n + np.arange(N_THETA)]
        cols = rows + n * cross if cross else rows
        cols[width * n:] = T * n + np.arange(N_THETA)
        H[np.ix_(rows, cols)] += values[t]
        if cross:
            H[np.ix_(cols, rows)] += values[t].T


def test_banded_assembly_is_the_dense_scatter():
    n, T = 3, 7
    a = HessianAssembly(T, n)
    rng = np.random.default_rng(2)
    store, H = a.store(), np.zeros((a.n, a.n))
    for width in (1, 2, 3):
        k = width * n + N_THETA
        v = rng.standard_normal((T - width + 1, k, k))
        v = v + v.transpose(0, 2, 1)
        a.add_windows(store, v[:2], width)                  # in two chunks, as the stage does
        a.add_windows(store, v[2:], width, start=2)
        _dense_windows(a, H, v, width, cross=False)
    k = 3 * n + N_THETA
    c = rng.standard_normal((T - 3, k, k))
    a.add_cross(store, c[:3], 3)
    a.add_cross(store, c[3:], 3, start=3)
    _dense_windows(a, H, c, 3, cross=True)
    upper = np.asarray(ca.DM(a.sparsity, a.nonzeros()).full())
    assert np.array_equal(np.triu(H) != 0, upper != 0)
    assert np.allclose(upper, np.triu(H), rtol=0, atol=1e-12)
    assert a.gather.size == a.nnz
