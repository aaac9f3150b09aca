"""Quaternion-aware forward differences (ocp.differences): known motions, the explicit
Euler step they invert, sign invariance, numpy vs casadi, and bad input."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dynamics import quaternion as qn
from ocp.differences import PoseLayout, accelerations, aligned, euler_step, forward_differences, velocities

# a small pose: position (3), a quaternion, one angle, a second quaternion
LAYOUT = PoseLayout(12, (3, 8))


def unit(rng, n=4):
    x = rng.standard_normal(n)
    return x / np.linalg.norm(x)


def constant_rotation(q0, omega_body, dt, T):
    """q(t) = q0 o exp(omega t): constant body-frame angular velocity, exactly."""
    angle = np.linalg.norm(omega_body)
    return np.array([qn.product(q0, qn.from_axis_angle(omega_body, angle * dt * t)) for t in range(T)])


def test_layout_blocks():
    assert LAYOUT.n_v == 10
    assert LAYOUT.blocks() == [
        ("plain", 0, 0, 3),
        ("quaternion", 3, 3, 4),
        ("plain", 7, 6, 1),
        ("quaternion", 8, 7, 4),
    ]
    with pytest.raises(ValueError, match="overlap"):
        PoseLayout(10, (3, 5))
    with pytest.raises(ValueError, match="fit"):
        PoseLayout(6, (3,))


def test_constant_angular_velocity_to_first_order():
    rng = np.random.default_rng(1)
    omega = np.array([1.5, -2.0, 0.7])  # rad/s, body frame
    q0 = unit(rng)
    errors = []
    for dt in (0.04, 0.02, 0.01, 0.005):
        T = 12
        quats = constant_rotation(q0, omega, dt, T)
        poses = np.zeros((T, 12))
        poses[:, 0:3] = np.outer(np.arange(T) * dt, [0.3, -0.2, 1.0])  # constant linear velocity
        poses[:, 3:7] = quats
        poses[:, 7] = 0.5 * np.arange(T) * dt  # constant hinge rate
        poses[:, 8:12] = quats * np.where(np.arange(T) % 3 == 0, -1.0, 1.0)[:, None]  # sign flips
        v, vdot = forward_differences(poses, dt, LAYOUT)
        assert v.shape == (T - 1, 10) and vdot.shape == (T - 2, 10)
        np.testing.assert_allclose(v[:, 0:3], np.tile([0.3, -0.2, 1.0], (T - 1, 1)), atol=1e-12)
        np.testing.assert_allclose(v[:, 6], 0.5, atol=1e-12)
        np.testing.assert_allclose(v[:, 7:10], v[:, 3:6], atol=1e-12)  # signs do not matter
        err = np.abs(v[:, 3:6] - omega).max()
        # the estimate is 2 tan(|w| dt / 2) / dt along the axis: relative error (|w| dt)^2 / 12
        wdt = np.linalg.norm(omega) * dt
        np.testing.assert_allclose(np.linalg.norm(v[:, 3:6], axis=1), 2 * np.tan(wdt / 2) / dt, rtol=1e-10)
        assert err <= np.linalg.norm(omega) * dt  # O(dt) (in fact O(dt^2))
        np.testing.assert_allclose(vdot, 0.0, atol=1e-8)
        errors.append(err)
    assert all(b < 0.3 * a for a, b in zip(errors, errors[1:]))  # halving dt: 4x smaller


def test_world_frame_rotation_known_body_rates():
    """q(t) = exp(w t) o q0 with constant world w: the body rate is R(q0)^T w, constant."""
    rng = np.random.default_rng(2)
    q0, w = unit(rng), np.array([0.0, 0.0, 3.0])
    dt, T = 1e-3, 6
    quats = np.array([qn.product(qn.from_axis_angle(w, 3.0 * dt * t), q0) for t in range(T)])
    layout = PoseLayout(4, (0,))
    v = velocities(quats, dt, layout)
    np.testing.assert_allclose(v, np.tile(np.asarray(qn.rotation_matrix(q0)).T @ w, (T - 1, 1)), atol=1e-5)


def test_differences_invert_the_euler_step():
    rng = np.random.default_rng(3)
    dt, T = 1 / 30, 8
    q = np.zeros(12)
    q[0:3], q[3:7], q[7], q[8:12] = rng.standard_normal(3), unit(rng), 0.2, unit(rng)
    vs = rng.standard_normal((T - 1, 10)) * 3
    poses = [q]
    for t in range(T - 1):
        poses.append(euler_step(poses[-1], vs[t], dt, LAYOUT))
    poses = np.array(poses)
    v, vdot = forward_differences(poses, dt, LAYOUT)
    np.testing.assert_allclose(v, vs, atol=1e-11)
    np.testing.assert_allclose(vdot, (vs[1:] - vs[:-1]) / dt, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:7], axis=1), 1.0, atol=1e-15)


def test_unnormalised_quaternions_are_renormalised():
    rng = np.random.default_rng(4)
    poses = np.zeros((5, 12))
    poses[:, 3:7] = constant_rotation(unit(rng), np.array([0.2, 0.3, -0.4]), 0.1, 5)
    poses[:, 8:12] = constant_rotation(unit(rng), np.array([1.0, 0.0, 0.4]), 0.1, 5)
    scaled = poses.copy()
    scaled[:, 3:7] *= rng.uniform(0.5, 2.0, (5, 1))
    scaled[:, 8:12] *= rng.uniform(0.5, 2.0, (5, 1))
    np.testing.assert_allclose(velocities(scaled, 0.1, LAYOUT), velocities(poses, 0.1, LAYOUT), atol=1e-13)


@pytest.mark.parametrize("kind", ["SX", "MX", "DM"])
def test_casadi_and_numpy_agree(kind):
    rng = np.random.default_rng(5)
    T, dt = 9, 0.02
    poses = np.zeros((T, 12))
    poses[:, 0:3] = np.cumsum(rng.standard_normal((T, 3)) * 0.01, axis=0)
    poses[:, 3:7] = constant_rotation(unit(rng), rng.standard_normal(3), dt, T) * rng.uniform(0.8, 1.2, (T, 1))
    poses[:, 7] = np.cumsum(rng.standard_normal(T)) * 0.01
    poses[:, 8:12] = constant_rotation(unit(rng), rng.standard_normal(3) * 4, dt, T) * np.sign(rng.standard_normal((T, 1)))
    v_np, a_np = forward_differences(poses, dt, LAYOUT)
    if kind == "DM":
        v_ca, a_ca = forward_differences(ca.DM(poses.T), dt, LAYOUT)
        assert isinstance(v_ca, ca.DM)
    else:
        sym = getattr(ca, kind).sym("Q", 12, T)
        v_sym, a_sym = forward_differences(sym, dt, LAYOUT)
        assert isinstance(v_sym, getattr(ca, kind)) and v_sym.shape == (10, T - 1) and a_sym.shape == (10, T - 2)
        v_ca, a_ca = ca.Function("d", [sym], [v_sym, a_sym])(poses.T)
    np.testing.assert_allclose(np.array(v_ca).T, v_np, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(np.array(a_ca).T, a_np, rtol=1e-12, atol=1e-11)
    # the casadi Euler step matches numpy too
    step_np = euler_step(poses[0], v_np[0], dt, LAYOUT)
    step_ca = euler_step(ca.DM(poses[0]), ca.DM(v_np[0]), dt, LAYOUT)
    np.testing.assert_allclose(np.array(step_ca).ravel(), step_np, atol=1e-15)


def test_body3d_layout(female_body):
    body = female_body
    layout = PoseLayout.of(body)
    assert (layout.n_q, layout.n_v) == (35, 29)
    q = body.reference_q()
    v = np.random.default_rng(6).standard_normal(29)
    nxt = euler_step(q, v, 0.01, layout)
    np.testing.assert_allclose(velocities(np.stack([q, nxt]), 0.01, layout)[0], v, atol=1e-11)
    # the Euler step is the body's own qdot to first order
    qdot = np.array(body.qdot_from_v(q, v)).ravel()
    np.testing.assert_allclose((nxt - q) / 0.01, qdot, atol=0.05 * np.abs(qdot).max())


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: velocities(np.zeros((1, 12)), 0.1, LAYOUT), "shape"),
        (lambda: velocities(np.zeros((4, 11)), 0.1, LAYOUT), "shape"),
        (lambda: velocities(ca.SX.sym("q", 11, 4), 0.1, LAYOUT), "shape"),
        (lambda: velocities(np.ones((4, 12)), 0.0, LAYOUT), "dt"),
        (lambda: velocities(np.ones((4, 12)), float("nan"), LAYOUT), "dt"),
        (lambda: accelerations(np.ones((1, 10)), 0.1), "velocity"),
    ],
)
def test_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_aligned_pairs_differences_with_the_frames_they_belong_to():
    """On a cubic p(t) = t^3 (third derivative 6): "centred" evaluates at frame k+1 with the
    mean of the two adjacent forward differences, 3 t^2 + dt^2, and the second difference,
    exact for a cubic; "euler" pairs the same second difference with frame k, where it is
    off by exactly 6 dt (the one-frame lag)."""
    dt = 0.01
    t = np.arange(8) * dt
    p = (t**3)[:, None]
    layout = PoseLayout(1)
    c = aligned(p, dt, layout, "centred")
    np.testing.assert_array_equal(c.frames, np.arange(1, 7))
    tc = t[c.frames]
    np.testing.assert_allclose(c.q[:, 0], tc**3, rtol=1e-15)
    np.testing.assert_allclose(c.v[:, 0], 3 * tc**2 + dt**2, atol=1e-12)
    np.testing.assert_allclose(c.vdot[:, 0], 6 * tc, atol=1e-9)
    e = aligned(p, dt, layout, "euler")
    np.testing.assert_array_equal(e.frames, np.arange(0, 6))
    np.testing.assert_allclose(e.q[:, 0], t[:6] ** 3, rtol=1e-15)
    np.testing.assert_allclose(e.vdot[:, 0] - 6 * t[:6], 6 * dt, atol=1e-9)
    with pytest.raises(ValueError, match="alignment"):
        aligned(p, dt, layout, "backward")
    with pytest.raises(ValueError, match="T >= 3"):
        aligned(p[:2], dt, layout)
