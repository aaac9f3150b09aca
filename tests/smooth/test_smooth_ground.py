"""The smoother's start plane (problems.smooth.ground) and the distributed contact model
(problems.smooth.forces) against hand-computed cases, and the start plane of the corrupted
OpenSim walk (issue 12: it started 35 deg off and 16 cm under the floor with the E_root
fit of the spring law)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import plane_normal
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion_file import read_motion
from problems.smooth import ground, smoother
from problems.smooth.corpus import build_clip
from problems.smooth.energy import build_energy
from problems.smooth.forces import cholesky, distributed_forces, forward_substitution
from problems.smooth.weights import ContactConstants, Weights

UP = np.array([0.0, 0.0, 1.0])


def _angle_deg(a, b) -> float:
    return math.degrees(math.acos(float(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))))


def test_robust_plane_recovers_a_tilted_floor_despite_outliers():
    rng = np.random.default_rng(0)
    normal = np.array([math.sin(0.03), 0.0, math.cos(0.03)])
    xy = rng.uniform(-2, 2, (200, 2))
    z = (0.05 - normal[0] * xy[:, 0]) / normal[2]                 # n . p = 0.05
    points = np.column_stack([xy, z + rng.normal(0, 0.002, 200)])
    points[:20, 2] += 0.3                                          # swing feet taken for planted
    n, offset = ground.robust_plane(points, UP)
    assert _angle_deg(n, normal) < 0.2
    assert offset == pytest.approx(0.05, abs=0.002)


def test_robust_plane_keeps_undetermined_directions_level():
    # every point on one line along x: the roll about x is not seen, the prior keeps it level
    x = np.linspace(0, 3, 50)
    points = np.column_stack([x, np.zeros(50), 0.01 * x])
    n, _ = ground.robust_plane(points, UP)
    assert abs(n[1]) < 1e-9 and _angle_deg(n, [-0.01, 0, 1]) < 0.1


def test_planted_points_take_the_slow_lower_foot():
    T = 4
    soles = np.zeros((T, 2, 4, 3))
    soles[:, 0, :, 2] = [0.0, 0.01, 0.05, 0.06]                    # left foot planted
    soles[:, 1, :, 2] = 0.2
    soles[:, 1, :, 0] = np.arange(T)[:, None] * 0.1               # right foot moving 3 m/s at 30 Hz
    points, stance = ground.planted_points(soles, UP, 30.0)
    assert points.shape == (2 * T, 3) and np.all(points[:, 0] == 0.0)
    assert sorted(points[:, 2]) == [0.0] * T + [0.01] * T and np.all(stance == 0)


def test_cholesky_and_substitution_by_hand():
    K = np.array([[4.0, 2.0], [2.0, 3.0]])
    L = cholesky(ca.SX(K))
    assert float(ca.evalf(L[0][0])) == pytest.approx(2.0)
    assert float(ca.evalf(L[1][0])) == pytest.approx(1.0)
    assert float(ca.evalf(L[1][1])) == pytest.approx(math.sqrt(2.0))
    u = np.asarray(ca.evalf(forward_substitution(L, ca.SX([2.0, 3.0])))).ravel()
    assert u == pytest.approx([1.0, math.sqrt(2.0)])


def test_distributed_forces_one_point_under_the_pelvis():
    # one point straight below the pelvis origin, confidence 1: a vertical need r0 = (0, 0, g)
    # is shared between the point (variance gn^2) and the residual (sigma_rf^2) by their variances
    c = ContactConstants(force_normal=10.0, force_tangential=3.0, push_passes=0)
    sf, st = 0.05, 0.01
    r0 = ca.SX([0, 0, 9.81, 0, 0, 0])
    u, f, residual = distributed_forces(r0, ca.SX([[0], [0], [-1.0]]), ca.SX.zeros(3), ca.SX(UP), ca.SX([1.0]),
                                        sf, st, c)
    f, residual, u = (np.asarray(ca.evalf(x)).ravel() for x in (f, residual, u))
    share = 100.0 / (100.0 + sf**2)
    assert f == pytest.approx([0, 0, 9.81 * share], rel=1e-9, abs=1e-12)
    assert residual == pytest.approx([0, 0, 9.81 * (1 - share), 0, 0, 0], rel=1e-9, abs=1e-12)
    # E_root + prior = 1/2 r0^T K^-1 r0 = 1/2 |u|^2
    assert 0.5 * u @ u == pytest.approx(0.5 * 9.81**2 / (100.0 + sf**2), rel=1e-9)
    # and it equals the residual's E_root plus the force prior at the optimum
    assert 0.5 * u @ u == pytest.approx(0.5 * residual[2] ** 2 / sf**2 + 0.5 * f[2] ** 2 / 100.0, rel=1e-9)


def test_touch_scales_each_final_force_after_the_best_factor():
    # the unilateral point of the test below with a touch factor of 0.3: its force is 0.3 times
    # the force without it (the best factor, computed before the touch, cannot make up for it),
    # and the residual is what that force leaves
    c = ContactConstants(force_normal=10.0, force_tangential=3.0, push_passes=3, push_scale=0.1, push_std=0.2)
    r0 = ca.SX([0, 0, 9.81, 0, 0, 0])
    args = (r0, ca.SX([[0], [0], [-1.0]]), ca.SX.zeros(3), ca.SX(UP), ca.SX([1.0]), 0.05, 0.01, c)
    _, f_free, _ = distributed_forces(*args)
    u, f, residual = distributed_forces(*args, touch=ca.SX([0.3]))
    f_free, f, residual, u = (np.asarray(ca.evalf(x)).ravel() for x in (f_free, f, residual, u))
    assert f_free[2] > 9.0
    assert f == pytest.approx(0.3 * f_free, rel=1e-12, abs=1e-12)
    assert residual == pytest.approx([0, 0, 9.81 - 0.3 * f_free[2], 0, 0, 0], rel=1e-12, abs=1e-12)
    assert u[2] == pytest.approx(residual[2] / 0.05, rel=1e-12)           # E_root = |u|^2 / 2 of (6.9)


def test_default_touch_constants_and_validation():
    # s(-(d - 2 cm); 300) = (1 + tanh(-150 (d - 0.02))) / 2: 0.95 at 1 cm, 1/2 at 2 cm, 0.05 at 3 cm
    c = ContactConstants()
    assert (c.touch_height, c.touch_zeta, c.gate_zeta) == (0.02, 300.0, 300.0)
    touch = lambda d: 0.5 * (1 + math.tanh(-0.5 * c.touch_zeta * (d - c.touch_height)))  # noqa: E731
    assert touch(0.01) == pytest.approx(0.9526, abs=1e-4)
    assert touch(0.02) == 0.5
    assert touch(0.03) == pytest.approx(0.0474, abs=1e-4)
    with pytest.raises(ValueError, match="touch_zeta"):
        ContactConstants(touch_zeta=0.0)
    with pytest.raises(ValueError, match="touch_height"):
        ContactConstants(touch_height=math.inf)


def test_touch_height_none_leaves_the_energys_forces_untouched():
    # the energy's per-point forces (build_energy's inverse dynamics, distributed model) of a
    # standing body over a plane tilted so that its 8 sole points sit 0-3 cm above it: with
    # touch_height=None (touch off) they carry the body (E_root ~ 0); with the default 2 cm each
    # is that force times s(-(d - 0.02); 300) (0.05 at 3 cm), as the best factor comes first
    body = Body3D(BodyParams(1.7, 70.0, "male"))
    q, zero = body.reference_q(), np.zeros(body.n_v)
    soles = [k for k, seg in enumerate(body.contact_point_segments) if seg in ("l_foot", "r_foot")]
    theta = np.array([0.08, 0.05, -0.012, 0.0, 0.0, 2.3, 0.7, 0.7])   # ground_a, ground_b, offset, ...
    d = plane_normal(theta[0], theta[1], UP) @ np.asarray(body.contact_points(q))[:, soles] - theta[2]
    assert d.min() > 0.0 and d.max() > 0.03
    forces = {}
    for height in (None, 0.02):
        fns = build_energy(body, ("pelvis",), UP, 30.0, Weights(), contact=ContactConstants(touch_height=height),
                           contact_segments=("l_foot", "r_foot"))
        forces[height] = np.asarray(fns.inverse(q, zero, zero, theta)[5])[:, soles]
    weight = body.total_mass * STANDARD_GRAVITY
    assert forces[None][2].sum() == pytest.approx(weight, rel=0.01)
    touch = 0.5 * (1 + np.tanh(-0.5 * 300.0 * (d - 0.02)))
    assert forces[0.02] == pytest.approx(touch * forces[None], rel=1e-9, abs=1e-9 * weight)


def _softplus(x: float, scale: float) -> float:
    return max(x, 0.0) + scale * math.log1p(math.exp(-abs(x) / scale)) + 0.01 * scale


def test_unilateral_passes_one_point_by_hand():
    # the same point with the unilateral passes: each pass is the Gaussian closed form around the
    # previous force pushed through softplus (prior std push_std), the result pushed through it
    # once more and scaled by the best non-negative factor, the residual what it leaves: by
    # hand, a scalar recursion
    c = ContactConstants(force_normal=10.0, force_tangential=3.0, push_passes=3, push_scale=0.1, push_std=0.2)
    sf = 0.05
    r0 = ca.SX([0, 0, 9.81, 0, 0, 0])
    _, f, residual = distributed_forces(r0, ca.SX([[0], [0], [-1.0]]), ca.SX.zeros(3), ca.SX(UP), ca.SX([1.0]),
                                        sf, 0.01, c)
    fz = 9.81 * 100.0 / (100.0 + sf**2)
    for _ in range(3):
        mean = 1.0 / (1.0 + 1e-4) * _softplus(fz, 0.1)
        fz = mean + 0.2**2 / (0.2**2 + sf**2) * (9.81 - mean)
    fz = 1.0 / (1.0 + 1e-4) * _softplus(fz, 0.1)
    wb, wr = fz / sf, 9.81 / sf                                  # the line search along it
    fz *= _softplus(wb * wr / (wb * wb + 1e-9), 0.001) - 1e-5
    f, residual = (np.asarray(ca.evalf(x)).ravel() for x in (f, residual))
    assert f == pytest.approx([0, 0, fz], rel=1e-9, abs=1e-12)
    assert residual[2] == pytest.approx(9.81 - fz, rel=1e-9)


def test_unilateral_contact_does_not_pull():
    # a need pointing DOWN (the body accelerates down faster than gravity): the Gaussian model
    # supplies it by a pulling normal force; the unilateral passes leave it to the root residual
    r0 = ca.SX([0, 0, -5.0, 0, 0, 0])
    points = ca.SX([[0.1, -0.1, 0.1, -0.1], [0.05, 0.05, -0.05, -0.05], [-1.0, -1.0, -1.0, -1.0]])
    conf = ca.SX([[1.0, 1.0, 1.0, 1.0]])
    _, f0, _ = distributed_forces(r0, points, ca.SX.zeros(3), ca.SX(UP), conf, 0.05, 0.01,
                                  ContactConstants(push_passes=0))
    _, f, residual = distributed_forces(r0, points, ca.SX.zeros(3), ca.SX(UP), conf, 0.05, 0.01, ContactConstants())
    fn0, fn = (np.asarray(ca.evalf(x))[2] for x in (f0, f))
    assert fn0.sum() == pytest.approx(-5.0, rel=1e-3)               # pulls 5 m/s^2
    assert fn.min() >= 0.0                                           # never pulls
    assert fn.max() < 1e-3                                           # nor pushes: nothing to push against
    assert np.asarray(ca.evalf(residual)).ravel()[2] == pytest.approx(-5.0, abs=4e-3)   # the root carries it


def test_unilateral_contact_never_worse_than_no_contact():
    # whatever the need, the pushing forces are scaled by the best non-negative factor: the
    # whitened residual never exceeds the need itself (f = 0 is always available), up to the
    # smoothing of that factor's max(0, .) (softplus of width 0.001: alpha(0) = 0.0007)
    rng = np.random.default_rng(0)
    points = ca.SX([[0.1, -0.1, 0.1, -0.1], [0.05, 0.05, -0.05, -0.05], [-1.0, -1.0, -1.0, -1.0]])
    w = np.array([1 / 0.05] * 3 + [1 / 0.01] * 3)
    for _ in range(20):
        r0 = rng.normal(0, [10, 10, 10, 3, 3, 3])
        u, f, _ = distributed_forces(ca.SX(r0), points, ca.SX.zeros(3), ca.SX(UP), ca.SX([[1.0] * 4]), 0.05, 0.01,
                                     ContactConstants())
        assert np.linalg.norm(np.asarray(ca.evalf(u)).ravel()) <= np.linalg.norm(w * r0) * (1 + 1e-5)
        assert np.asarray(ca.evalf(f))[2].min() >= 0.0


def test_unilateral_forces_stay_in_the_friction_cone():
    # a horizontal need of 8 m/s^2 with a vertical one of g on four points: friction 0.7 can give
    # at most 0.7 g = 6.9 tangentially; no point's tangential force exceeds a_tan times its normal one
    r0 = ca.SX([8.0, 0, 9.81, 0, 0, 0])
    points = ca.SX([[0.1, -0.1, 0.1, -0.1], [0.05, 0.05, -0.05, -0.05], [-1.0, -1.0, -1.0, -1.0]])
    c = ContactConstants()
    _, f, residual = distributed_forces(r0, points, ca.SX.zeros(3), ca.SX(UP), ca.SX([[1.0] * 4]), 0.05, 0.01, c)
    f = np.asarray(ca.evalf(f))
    assert np.all(np.hypot(f[0], f[1]) <= c.a_tan * f[2] + 1e-12)
    assert f[0].sum() <= c.a_tan * f[2].sum() + 1e-12
    assert np.asarray(ca.evalf(residual)).ravel()[0] >= 8.0 - c.a_tan * 9.81 - 1e-9


def test_no_confidence_no_force():
    u, f, residual = distributed_forces(ca.SX([1, 2, 3, 0.1, 0.2, 0.3]), ca.SX([[0.3], [0.1], [-1.0]]),
                                        ca.SX.zeros(3), ca.SX(UP), ca.SX([0.0]), 0.05, 0.01, ContactConstants())
    assert np.abs(np.asarray(ca.evalf(f))).max() == 0.0
    assert np.asarray(ca.evalf(residual)).ravel() == pytest.approx([1, 2, 3, 0.1, 0.2, 0.3])


@pytest.mark.slow
def test_start_plane_of_the_corrupted_opensim_walk(data_dir):
    """Measured (e98d632): 0.16 deg and 2.5 cm off (the spring law's E_root fit started 35 deg and -16 cm off)."""
    clip = build_clip(read_motion(data_dir / "opensim_gait2354_walk.h5"), "opensim_gait2354_walk", "global", 0)
    m = clip.motion
    fit = fit_motion(m, smoothness=smoother.INIT_SMOOTHNESS_S)
    normal, offset = ground.sole_plane(fit.body, fit.q, UP, m.fps)
    true_normal, true_offset = m.reference_ground
    assert _angle_deg(normal, true_normal) < 2.0
    assert abs(offset - true_offset) < 0.03
