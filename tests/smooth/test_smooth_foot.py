"""The load-weighted foot terms (:mod:`problems.smooth.foot_terms`, issue 12 item 5): each
residual against a hand-computed value on a tiny case, their rate rescaling, and the term
inside a smoothing stage: its gradient against finite differences and the stage's
Gauss-Newton Hessian against CasADi's (J^T J of the foot residuals)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from dynamics.body3d import Body3D
from dynamics.body3d.params import BodyParams
from dynamics.gravity import STANDARD_GRAVITY
from problems.smooth.energy import build_energy, sequence_energy
from problems.smooth.foot_terms import FootTerms, foot_force_channels, foot_residuals, load_shares
from problems.smooth.stage import Stage
from problems.smooth.weights import ContactConstants, Weights

UP = np.array([0.0, 0.0, 1.0])
NAMES = ("pelvis", "l_knee", "r_ankle", "l_toe")
THETA = np.array([0.02, -0.01, 0.0, 0.01, 0.02, 2.3, 0.7, 0.7])
DYNAMIC = ("root", "torque_smooth", "foot", "force_smooth")


def _numbers(x) -> np.ndarray:
    return np.asarray(ca.DM(x)).ravel()


def test_residuals_by_hand():
    """Two points, level ground: point 0 carries half the body weight and slides at
    (0.1, 0, 0.2) m/s 3 mm up; point 1 carries nothing. Slide residual s v_t / sigma =
    0.5 (0.1, 0, 0) / 0.05 = (1, 0, 0) (the normal speed left out), height 0.5 0.003 / 0.005
    = 0.3; point 1's are zero whatever its speed and height."""
    g = STANDARD_GRAVITY
    forces = ca.DM([[0.4, 0.0], [0.0, 0.0], [0.5 * g, 0.0]])
    heights = ca.DM([[0.003, 0.05]])
    velocities = ca.DM([[0.1, 2.0], [0.0, -1.0], [0.2, 0.5]])
    e = _numbers(foot_residuals(forces, heights, velocities, ca.DM(UP), FootTerms(0.05, 0.005)))
    assert np.allclose(e, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0], rtol=0, atol=1e-12)
    assert np.allclose(_numbers(load_shares(forces, ca.DM(UP))), [0.5, 0.0], atol=1e-15)
    only = _numbers(foot_residuals(forces, heights, velocities, ca.DM(UP), FootTerms(None, 0.005)))
    assert np.allclose(only, [0.3, 0.0], atol=1e-12)
    # with a share floor of 0.05 the factor is s / sqrt(s + 0.05) = 0.5 / sqrt(0.55)
    k = 0.5 / math.sqrt(0.55)
    floored = _numbers(foot_residuals(forces, heights, velocities, ca.DM(UP), FootTerms(0.05, 0.005, 0.05)))
    assert np.allclose(floored, [2 * k, 0, 0, 0, 0, 0, 0.6 * k, 0], rtol=0, atol=1e-12)


def test_tilted_vertical_by_hand():
    """A vertical tilted 30 deg about x: the share is the force along it, the tangential
    velocity the part orthogonal to it."""
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    n = np.array([0.0, -s, c])
    f = n * STANDARD_GRAVITY          # carries the whole body weight along n
    v = np.array([0.0, 0.0, 1.0])     # vertical: tangential part v - (n.v) n
    vt = v - c * n
    e = _numbers(foot_residuals(ca.DM(f), ca.DM([[0.01]]), ca.DM(v), ca.DM(n), FootTerms(0.1, 0.01)))
    assert np.allclose(e, [*(vt / 0.1), 1.0], atol=1e-12)


def test_rate_rescaling_and_validation():
    """(*) deviations of Table 6.1: times sqrt(rate / 30)."""
    t = FootTerms(0.05, 0.005).at_rate(120.0)
    assert t.sigma_slide == pytest.approx(0.1) and t.sigma_height == pytest.approx(0.01) and t.rate_hz == 120.0
    assert FootTerms(None, 0.005).at_rate(120.0).sigma_slide is None
    assert FootTerms(0.05, None).n_residuals(8) == 24 and FootTerms().n_residuals(8) == 32
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            FootTerms(sigma_slide=bad)


@pytest.fixture(scope="module")
def body() -> Body3D:
    return Body3D(BodyParams(1.7, 70.0, "male"))


@pytest.fixture(scope="module")
def stage(body) -> Stage:
    """A Gauss-Newton stage of 5 frames with the foot terms, one thread."""
    contact = ContactConstants(foot=FootTerms(0.05, 0.005))
    return Stage(body, NAMES, UP, 5, 30.0, Weights(), contact=contact, contact_segments=("l_foot", "r_foot"),
                 threads=1)


def test_foot_term_acts_and_its_gradient_is_finite_differences(body):
    """The foot term is on (nonzero here, feet in the ground) and its gradient (CasADi
    reverse mode through the closed-form forces) matches central differences along random
    directions of the poses and theta."""
    fns = build_energy(body, NAMES, UP, 30.0, Weights(), contact=ContactConstants(foot=FootTerms(0.05, 0.005)),
                       contact_segments=("l_foot", "r_foot"))
    T, n_q = 5, body.n_q
    rng = np.random.default_rng(0)
    q = np.tile(body.reference_q(), (T, 1)) + 0.05 * rng.standard_normal((T, n_q))
    q[:, 0] += 0.04 * np.arange(T)
    q[:, 2] -= 0.1 + 0.01 * np.arange(T)
    x0 = np.concatenate([q.ravel(), THETA])
    xs = ca.MX.sym("x", x0.size)
    Q, th = ca.reshape(xs[: T * n_q], n_q, T), xs[T * n_q:]
    Y, W = ca.DM.zeros(3 * len(NAMES), T), ca.DM.ones(len(NAMES), T)
    foot = sequence_energy(fns, Q, th, Y, W, Q)["foot"]
    fn = ca.Function("foot", [xs], [foot, ca.gradient(foot, xs)])
    value, grad = (np.asarray(v).ravel() for v in fn(x0))
    assert value[0] > 1.0
    h = 1e-6
    for _ in range(3):
        d = rng.standard_normal(x0.size)
        d /= np.linalg.norm(d)
        fd = (float(fn(x0 + h * d)[0]) - float(fn(x0 - h * d)[0])) / (2 * h)
        assert fd == pytest.approx(grad @ d, rel=1e-5, abs=1e-7 * value[0])


@pytest.mark.slow
def test_gauss_newton_hessian_includes_the_foot_residuals(body, stage, window_case):
    """CasADi's exact Hessian of every other term plus J^T J of the stacked residual
    (torque differences, whitened root wrench, foot residuals): 1/2 |r|^2 is E_root +
    E_smooth + E_foot."""
    T = stage.T
    x, p = window_case(stage, body, THETA, seed=2)
    xs, ps = ca.MX.sym("x", stage.n_x), ca.MX.sym("p", stage.n_p)
    terms = sequence_energy(stage.fns, *stage._split(xs, ps))
    rest = sum(v for k, v in terms.items() if k not in DYNAMIC)
    Q = ca.reshape(xs[: T * body.n_q], body.n_q, T)
    th = xs[T * body.n_q:]
    _, tau_s, _, rf, rt, _ = stage.fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], th)
    e = stage.fns.foot.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], th)
    w8, m = stage.weights, body.total_mass
    r = ca.vertcat(ca.vec(tau_s[:, 1:] - tau_s[:, :-1]), ca.vec(rf) / (m * w8.sigma_rf),
                   ca.vec(rt) / (m * w8.sigma_rtau), ca.vec(e))
    check = ca.Function("check", [xs, ps], [0.5 * ca.sumsqr(r) - sum(terms[k] for k in DYNAMIC)])
    total = sum(float(ca.Function("e", [xs, ps], [terms[k]])(x, p)) for k in DYNAMIC)
    assert abs(float(check(x, p))) <= 1e-9 * total
    Jr = ca.jacobian(r, xs)
    reference = np.asarray(ca.Function("h", [xs, ps], [ca.hessian(rest, xs)[0] + ca.mtimes(Jr.T, Jr)])(x, p))
    H = stage.hessian_dense(x, p)
    assert float(np.abs(H - reference).max() / np.abs(reference).max()) <= 1e-10


def test_foot_force_channels_by_hand():
    """Each foot's summed force over sigma_dforce, feet in sorted segment order; sigma_dforce
    is a (+) deviation of Table 6.1's rescaling (times sqrt(30 / rate))."""
    forces = ca.DM([[1.0, 2.0, -1.0], [0.0, 1.0, 0.5], [3.0, 4.0, 2.0]])
    out = _numbers(foot_force_channels(forces, ["r_foot", "l_foot", "r_foot"], FootTerms(sigma_dforce=2.0)))
    assert np.allclose(out, [1.0, 0.5, 2.0, 0.0, 0.25, 2.5], rtol=0, atol=1e-15)
    assert FootTerms(sigma_dforce=1.0).at_rate(120.0).sigma_dforce == pytest.approx(0.5)
    assert FootTerms(sigma_dforce=None).at_rate(120.0).sigma_dforce is None
    with pytest.raises(ValueError):
        FootTerms(sigma_dforce=0.0)


def test_force_smoothness_is_the_feet_force_differences(body):
    """E_force_smooth = 1/2 sum_t sum_feet |F_t+1 - F_t|^2 / (m sigma_dforce)^2 with F each
    foot's summed f_contact (N) of the same windows; the torque term is unchanged by the
    channels; without sigma_dforce the term is 0."""
    T, n_q = 6, body.n_q
    rng = np.random.default_rng(0)
    q = np.tile(body.reference_q(), (T, 1)) + 0.05 * rng.standard_normal((T, n_q))
    q[:, 0] += 0.04 * np.arange(T)
    q[:, 2] -= 0.1 + 0.01 * np.arange(T)
    Q, th = ca.DM(q.T), ca.DM(THETA)
    Y, W = ca.DM.zeros(3 * len(NAMES), T), ca.DM.ones(len(NAMES), T)
    feet = ("l_foot", "r_foot")
    with_f = build_energy(body, NAMES, UP, 30.0, Weights(), contact=ContactConstants(
        foot=FootTerms(0.05, 0.005, sigma_dforce=1.5)), contact_segments=feet)
    without = build_energy(body, NAMES, UP, 30.0, Weights(), contact=ContactConstants(
        foot=FootTerms(0.05, 0.005, sigma_dforce=None)), contact_segments=feet)
    terms = sequence_energy(with_f, Q, th, Y, W, Q)
    plain = sequence_energy(without, Q, th, Y, W, Q)
    fc = np.asarray(with_f.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], th)[5])
    segs = np.array(body.contact_point_segments)
    F = np.stack([fc.reshape(3, T - 2, -1)[:, :, segs == foot].sum(axis=2) for foot in feet])  # (2, 3, T-2)
    by_hand = 0.5 * np.sum((np.diff(F, axis=2) / (body.total_mass * 1.5)) ** 2)
    assert by_hand > 1.0
    assert float(terms["force_smooth"]) == pytest.approx(by_hand, rel=1e-9)
    assert float(terms["torque_smooth"]) == pytest.approx(float(plain["torque_smooth"]), rel=1e-12)
    assert float(plain["force_smooth"]) == 0.0
