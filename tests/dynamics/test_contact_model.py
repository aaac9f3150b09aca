"""The continuous contact law (thesis 5.4-5.6, SPEC section 5): physics properties, the
casadi Function against the independent numpy implementation, derivatives, invariance."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dynamics import contact
from dynamics.contact import THESIS, ContactLaw


UP = np.array([0.0, 0.0, 1.0])


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def _rotation(a):
    """A rotation matrix from 3 numbers (axis-angle via Rodrigues)."""
    a = np.asarray(a, float)
    theta = np.linalg.norm(a)
    if theta < 1e-12:
        return np.eye(3)
    k = a / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


def f_np(p, v, n=UP, offset=0.0, kN=10.0, dN=2.0, dT=3.0, law=THESIS):
    return law.numpy(p, v, n, offset, kN, dN, dT)


def test_bounds_are_the_spec_bounds():
    assert contact.KN_BOUNDS == (1.0, 20.0)
    assert contact.DN_BOUNDS == (0.1, 20.0)
    assert contact.DT_BOUNDS == (0.1, 20.0)
    assert (THESIS.distance_gain, THESIS.force_gain, THESIS.rest_shift) == (60.0, 5.0, 1.0)


@pytest.mark.parametrize("kwargs", [{"distance_gain": 0.0}, {"force_gain": -5.0},
                                    {"distance_gain": float("inf")}, {"rest_shift": float("nan")}])
def test_law_constants_validated(kwargs):
    with pytest.raises(ValueError, match="ContactLaw"):
        ContactLaw(**kwargs)


def test_far_above_the_plane_no_force_and_along_normal():
    n = _unit([0.2, -0.1, 1.0])
    tangent = np.array([0.3, 0.4, 0.0]) - (0.3 * n[0] + 0.4 * n[1]) * n
    for kN in (1.0, 20.0):
        f = f_np(0.5 * n + tangent, np.zeros(3), n, 0.0, kN)           # d = 0.5 m
        assert np.linalg.norm(f) < 1e-20                # h(-30) ~ 1e-26 (0 in doubles)
        for d in (0.2, 0.05, 0.0, -0.05):               # where it is not 0: a push along +n
            f = f_np(d * n + tangent, np.zeros(3), n, 0.0, kN)
            assert f @ n > 0 and np.linalg.norm(np.cross(f, n)) <= 1e-12 * np.linalg.norm(f)
    # 5 cm up: 0.25 % of the spring, 1.7 cm up: 12 %
    assert f_np([0, 0, 0.05], np.zeros(3), kN=10.0)[2] == pytest.approx(10 * 0.95 * 0.5 * (1 + np.tanh(-3)), rel=1e-12)
    assert f_np([0, 0, 0.05], np.zeros(3), kN=10.0)[2] < 0.025


def test_on_the_surface_the_spring_pushes_with_kN_gated_by_one_half():
    """The "- 1" of (5.5): n_c = kN at d = 0, and the distance sigmoid is 1/2 there."""
    for kN in (1.0, 9.81, 20.0):
        f = f_np([0.1, 0.2, 0.0], np.zeros(3), kN=kN)
        np.testing.assert_allclose(f, [0, 0, kN * 0.5 * 0.5 * (1 + np.tanh(5 * kN))], rtol=1e-14)
    # without the shift (rest_shift = 0) it is a conventional spring: no force at the surface
    law = ContactLaw(rest_shift=0.0)
    assert abs(f_np([0, 0, 0.0], np.zeros(3), law=law)[2]) < 1e-12
    assert f_np([0, 0, -0.01], np.zeros(3), law=law)[2] > 0


def test_force_grows_with_penetration():
    d = np.linspace(0.2, -0.5, 141)
    for kN in (1.0, 5.0, 12.0, 20.0):
        fz = f_np(np.vstack([np.zeros_like(d), np.zeros_like(d), d]), np.zeros((3, d.size)), kN=kN)[2]
        assert np.all(np.diff(fz) > 0)
        assert fz[-1] == pytest.approx(kN * 1.5, rel=1e-6)   # deep: the full spring kN (1 - d)


def test_normal_damping_opposes_normal_velocity():
    n = _unit([0.3, 0.0, 1.0])
    p = -0.02 * n                                        # 2 cm inside
    rest = f_np(p, np.zeros(3), n, dN=4.0) @ n
    into = f_np(p, -0.5 * n, n, dN=4.0) @ n              # moving into the ground: more push
    out = f_np(p, 0.5 * n, n, dN=4.0) @ n                # moving out: less push
    assert into > rest > out > 0
    gate = 0.5 * (1 + np.tanh(60 * 0.02))
    # in the linear regime (h(5 n_c) = 1 to 1e-15) the difference is exactly dN |v| h(-60 d)
    assert into - rest == pytest.approx(4.0 * 0.5 * gate, rel=1e-9)
    assert rest - out == pytest.approx(4.0 * 0.5 * gate, rel=1e-9)


def test_ground_does_not_pull():
    """Leaving fast enough that the spring + damper would pull (n_c < 0): ~no force."""
    n_c = -10.0 * (-0.01 - 1) - 20.0 * 2.0               # kN 10, dN 20, leaving at 2 m/s
    assert n_c < -25
    f = f_np([0, 0, -0.01], [0.0, 0.0, 2.0], kN=10.0, dN=20.0, dT=5.0)
    assert np.linalg.norm(f) < 1e-40


def test_tangential_damping_opposes_sliding():
    n = _unit([-0.2, 0.1, 1.0])
    p = -0.01 * n
    rng = np.random.default_rng(1)
    for _ in range(20):
        v = rng.normal(size=3)
        v_t = v - (v @ n) * n
        f = f_np(p, v, n, dT=3.0)
        f_t = f - (f @ n) * n
        assert f_t @ v_t < 0
        assert np.linalg.norm(np.cross(f_t, v_t)) < 1e-12 * np.linalg.norm(f_t) * np.linalg.norm(v_t)
        n_c = -10.0 * (-0.01 - 1) - 2.0 * (v @ n)
        gate = 0.5 * (1 + np.tanh(0.6)) * 0.5 * (1 + np.tanh(5 * n_c))
        np.testing.assert_allclose(f_t, -3.0 * gate * v_t, rtol=1e-12, atol=1e-15)


def _random_inputs(rng, n_points):
    n = _unit(rng.normal(size=3) * 0.3 + UP)
    offset = rng.uniform(-0.5, 0.5)
    tang = rng.normal(size=(3, n_points)) * 0.5
    d = rng.uniform(-0.1, 0.05, size=n_points)
    p = tang - n[:, None] * (n @ tang) + n[:, None] * (d + offset)
    v = rng.normal(size=(3, n_points))
    return p, v, n, offset, rng.uniform(*contact.KN_BOUNDS), rng.uniform(*contact.DN_BOUNDS), rng.uniform(*contact.DT_BOUNDS)


@pytest.mark.parametrize("kind", [ca.SX, ca.MX])
def test_function_matches_numpy_and_is_vectorised(kind):
    rng = np.random.default_rng(7)
    p, v, n, offset, kN, dN, dT = _random_inputs(rng, 25)
    fun = THESIS.function(25, kind)
    assert fun.name_in() == list(contact.INPUT_NAMES) and fun.name_out() == ["f"]
    got = np.asarray(fun(p, v, n, offset, kN, dN, dT))
    assert got.shape == (3, 25)
    np.testing.assert_allclose(got, THESIS.numpy(p, v, n, offset, kN, dN, dT), rtol=1e-13, atol=1e-15)
    single = THESIS.function(1, kind)
    for j in (0, 13, 24):
        np.testing.assert_allclose(np.asarray(single(p[:, j], v[:, j], n, offset, kN, dN, dT)).ravel(),
                                   got[:, j], rtol=1e-14, atol=1e-16)


@pytest.mark.parametrize("outer", [ca.SX, ca.MX])
def test_function_embeds_in_sx_and_mx_graphs(outer):
    fun = THESIS.function(2)
    p = outer.sym("p", 3, 2)
    theta = outer.sym("theta", 3)
    expr = fun(p, ca.DM.zeros(3, 2), ca.DM(UP), 0.0, theta[0], theta[1], theta[2])
    assert isinstance(expr, outer)
    g = ca.Function("g", [p, theta], [ca.sumsqr(expr)])
    pts = np.array([[0.0, 1.0], [0.0, 0.0], [-0.01, 0.3]])
    ref = THESIS.numpy(pts, np.zeros((3, 2)), UP, 0.0, 10.0, 2.0, 3.0)
    assert float(g(pts, [10.0, 2.0, 3.0])) == pytest.approx(np.sum(ref ** 2), rel=1e-13)


def test_jacobian_matches_finite_differences():
    """Smoothness: casadi's exact Jacobian of f with respect to every input equals central
    differences of the numpy implementation (step 1e-6, error O(step^2))."""
    rng = np.random.default_rng(3)
    x = ca.SX.sym("x", 3 + 3 + 3 + 4)
    fun = THESIS.function(1)
    f = fun(x[0:3], x[3:6], x[6:9], x[9], x[10], x[11], x[12])
    jac = ca.Function("jacobian_f", [x], [ca.jacobian(f, x)])
    hess = ca.Function("hessian_f", [x], [ca.hessian(ca.sumsqr(f), x)[0]])

    def fx(z):
        return THESIS.numpy(z[0:3], z[3:6], z[6:9], z[9], z[10], z[11], z[12])

    for _ in range(10):
        p, v, n, offset, kN, dN, dT = _random_inputs(rng, 1)
        z = np.concatenate([p[:, 0], v[:, 0], n, [offset, kN, dN, dT]])
        step = 1e-6
        fd = np.column_stack([(fx(z + step * e) - fx(z - step * e)) / (2 * step) for e in np.eye(13)])
        exact = np.asarray(jac(z))
        assert np.max(np.abs(exact - fd)) < 1e-6 * max(1.0, np.max(np.abs(exact)))
        H = np.asarray(hess(z))
        assert np.all(np.isfinite(H)) and np.allclose(H, H.T)


@settings(max_examples=30, deadline=None, database=None, derandomize=True)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3), st.integers(0, 10_000))
def test_invariant_under_rotating_the_whole_scene(axis_angle, seed):
    rng = np.random.default_rng(seed)
    p, v, n, offset, kN, dN, dT = _random_inputs(rng, 6)
    R = _rotation(axis_angle)
    f = THESIS.numpy(p, v, n, offset, kN, dN, dT)
    f_rot = THESIS.numpy(R @ p, R @ v, R @ n, offset, kN, dN, dT)
    np.testing.assert_allclose(f_rot, R @ f, rtol=1e-10, atol=1e-12)
    # and under translating it: points by s, the plane offset by n . s
    s = rng.normal(size=3)
    f_shift = THESIS.numpy(p + s[:, None], v, n, offset + n @ s, kN, dN, dT)
    np.testing.assert_allclose(f_shift, f, rtol=1e-9, atol=1e-12)


def test_numpy_single_point_shape():
    f = THESIS.numpy([0.0, 0.0, -0.01], [0.1, 0.0, -0.2], UP, 0.0, 10.0, 2.0, 3.0)
    assert f.shape == (3,)
    assert THESIS.numpy(np.zeros((3, 4)), np.zeros((3, 4)), UP, 0.0, 10.0, 2.0, 3.0).shape == (3, 4)


def test_function_arguments_validated():
    with pytest.raises(ValueError, match="n_points"):
        THESIS.function(0)
    with pytest.raises(ValueError, match="kind"):
        THESIS.function(2, ca.DM)
