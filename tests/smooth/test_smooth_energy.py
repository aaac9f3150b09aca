"""Each term of the smoothing energy against a value computed by hand on a tiny case, and
the assembled exact Hessian against casadi's own."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from problems.smooth.energy import build_energy, contact_force, sequence_energy
from problems.smooth.stage import Stage
from problems.smooth.weights import ContactConstants, Weights

UP = np.array([0.0, 0.0, 1.0])
LEVEL = np.array([0.0, 0.0, 0.0, 0.0, 0.0, *np.log([10.0, 2.0, 3.0])])   # level ground at 0, gravity -z; kn, gn, g_tan
W30 = Weights()


@pytest.fixture(scope="module")
def body() -> Body3D:
    return Body3D(BodyParams(1.7, 70.0, "male"))


@pytest.fixture(scope="module")
def fns30(body):
    return build_energy(body, ("pelvis", "l_knee", "r_toe"), UP, 30.0, W30)


@pytest.fixture(scope="module")
def relative30(body):
    """fns30's energy on a pelvis-relative track (built once: 7-9 s each under load)."""
    return build_energy(body, ("pelvis", "l_knee", "r_toe"), UP, 30.0, W30, root_relative=True)


@pytest.fixture(scope="module")
def fns120(body):
    """The pelvis alone at 120 Hz (the (*) rescaling of Table 6.1)."""
    return build_energy(body, ("pelvis",), UP, 120.0, W30)


def s(x, zeta):
    return 0.5 * (1 + math.tanh(zeta * x / 2))


def test_contact_force_single_point_by_hand():
    p, pdot = ca.DM([0.0, 0.0, -0.01]), ca.DM([0.1, 0.0, -0.2])
    f = np.asarray(contact_force(p, pdot, ca.DM(UP), 0.0, 10.0, 2.0, 3.0)).ravel()
    l_n = 10 * (0.5 + 0.01) - 2 * (-0.2)
    fn = s(0.01, 100) * s(l_n, 5) * l_n
    # friction 3 * 0.1 = 0.3 is far below 0.7 fn: plain damping
    assert f == pytest.approx([-0.3, 0.0, fn], rel=1e-6, abs=1e-9)


def test_contact_force_friction_cap_by_hand():
    p, pdot = ca.DM([0.0, 0.0, 0.005]), ca.DM([1.0, 0.0, 0.0])
    f = np.asarray(contact_force(p, pdot, ca.DM(UP), 0.0, 10.0, 2.0, 20.0)).ravel()
    fn = s(-0.005, 100) * s(10 * 0.495, 5) * 10 * 0.495
    # 20 m/s^2 of damping exceeds 0.7 fn (~1.3): xi ~ 1, the cap a_tan fn / (0.01 + 1)
    assert f[2] == pytest.approx(fn, rel=1e-9)
    assert -f[0] == pytest.approx(0.7 * fn / 1.01, rel=1e-6)


def test_data_term_by_hand(body, fns30):
    q = body.reference_q()
    P = np.asarray(body.landmarks(q))
    cols = [body.landmark_names.index(n) for n in ("pelvis", "l_knee", "r_toe")]
    y = P[:, cols].copy()
    y[:, 1] += [0.01, 0.0, 0.0]        # 1 cm off at the knee
    w = np.array([1.0, 0.5, 1.0])
    data = float(fns30.frame(q, LEVEL, y, w)[0])
    assert data == pytest.approx(0.5 * (153 / 2) * math.log(1 + 1e-4 / (150 * 0.005**2)), rel=1e-9)


def test_data_term_root_relative_ignores_translation(body, relative30):
    fns = relative30
    q = body.reference_q()
    P = np.asarray(body.landmarks(q))
    cols = [body.landmark_names.index(n) for n in ("pelvis", "l_knee", "r_toe")]
    rel = P[:, cols] - P[:, [cols[0]]]
    assert float(fns.frame(q + np.r_[[3.0, -2.0, 1.0], np.zeros(32)], LEVEL, rel, np.ones(3))[0]) == pytest.approx(0, abs=1e-12)


def test_quaternion_norm_term_by_hand(body, fns30):
    q = body.reference_q()
    q[3:7] *= 1.1
    assert float(fns30.frame(q, LEVEL, np.zeros((3, 3)), np.zeros(3))[1]) == pytest.approx(W30.a_q * (1.21 - 1) ** 2)


def test_penetration_and_pelvis_terms_by_hand(body, fns30, fns120):
    q = body.reference_q()          # soles at z = 0
    heights = np.asarray(body.contact_points(q))[2]
    by_hand = float(np.sum(np.exp(-100 * heights)))
    assert np.sum(np.abs(heights) < 1e-12) == 8
    _, _, pen, pel, support = (float(v) for v in fns30.frame(q, LEVEL, np.zeros((3, 3)), np.zeros(3)))
    assert support == 0.0            # Table 6.1 has no support term (a_support 0)
    assert pen == pytest.approx(by_hand, rel=1e-9)
    assert pel == pytest.approx((q[2] - 1.0) ** 2 / 2, rel=1e-9)
    # 2 cm lower: every point contributes exp(2) times more; at 120 Hz a_d = sqrt(30/120)
    q[2] -= 0.02
    pen120 = float(fns120.frame(q, LEVEL, np.zeros((3, 1)), np.zeros(1))[2])
    assert pen120 == pytest.approx(0.5 * math.exp(2.0) * by_hand, rel=1e-9)


def test_slide_term_by_hand(body, fns30):
    q0 = body.reference_q()
    q1 = q0.copy()
    q1[0] += 0.01                   # 0.3 m/s forward at 30 Hz, every point alike
    heights = np.asarray(body.contact_points(q0))[2]
    segs = np.array(body.contact_point_segments)
    sig = 0.5 * (1 + np.tanh(-50 * heights))
    shat = np.array([sig[k] / (0.1 + sig[segs == segs[k]].sum()) for k in range(len(sig))])
    by_hand = shat.sum() * 0.3**2 / (2 * 0.05**2)
    assert float(fns30.pair(q0, q1, LEVEL)) == pytest.approx(by_hand, rel=1e-9)
    # the 8 sole points at d = 0 make 2 x 4 x 0.5 / (0.1 + 2) x 0.3^2 / (2 0.05^2) of it
    soles = np.abs(heights) < 1e-12
    assert shat[soles].sum() * 18 == pytest.approx(4 / 2.1 * 18, rel=1e-9)


def test_root_term_free_fall_and_held(body, fns30):
    dt = 1 / 30
    q = body.reference_q()
    q[2] += 2.0                      # far above the ground: no contact force
    frames = [q.copy() for _ in range(3)]
    for k in range(3):
        frames[k][2] -= 0.5 * 9.81 * (k * dt) ** 2
    root, *_ = fns30.dynamics(*frames, LEVEL)
    assert float(root) == pytest.approx(0.0, abs=1e-12)   # free fall needs no root force
    root, _, _, rf, rt, fc = fns30.dynamics(q, q, q, LEVEL)
    m = body.total_mass
    assert np.asarray(rf).ravel() == pytest.approx([0, 0, m * 9.81], rel=1e-9)
    cms, _ = body.segment_frames(q)
    masses = [seg.mass.mass for seg in body.skeleton.segments]
    com = np.asarray(cms) @ np.array(masses) / m
    torque = np.cross(com - q[0:3], [0, 0, m * 9.81])    # root holds the weight at the CM
    assert np.asarray(rt).ravel() == pytest.approx(torque, abs=1e-9)
    assert float(root) == pytest.approx(9.81**2 / (2 * 0.05**2) + np.sum((torque / m) ** 2) / (2 * 0.01**2), rel=1e-9)
    assert np.abs(np.asarray(fc)).max() < 1e-12


def test_torque_smoothness_and_gravity_terms(body, fns30):
    T = 5
    rng = np.random.default_rng(1)
    Q = np.tile(body.reference_q(), (T, 1)) + 0.02 * rng.standard_normal((T, body.n_q))
    Q[:, 2] += 1.0
    theta = LEVEL.copy()
    theta[0] = 0.03                 # ground tilted 0.03 rad, gravity still along -up
    terms = sequence_energy(fns30, ca.DM(Q.T), ca.DM(theta), ca.DM.zeros(9, T), ca.DM.zeros(3, T), ca.DM(Q.T))
    m, w8 = body.total_mass, W30
    sig = np.array(w8.torque_sigmas(body.joint_torque_names))
    from ocp.differences import PoseLayout, forward_differences
    v, vdot = forward_differences(Q, 1 / 30, PoseLayout.of(body))
    grav = np.array([0, 0, -9.81])
    taus = []
    for t in range(T - 2):          # torques with no contact force (the body is 1 m up)
        tau, _, _ = body.inverse_dynamics(Q[t], v[t], vdot[t], np.zeros((3, 88)), grav)
        taus.append(np.asarray(tau).ravel() / m / sig)
    by_hand = 0.5 * sum(np.sum((b - a) ** 2) for a, b in zip(taus, taus[1:]))
    assert float(terms["torque_smooth"]) == pytest.approx(by_hand, rel=1e-5)
    assert float(terms["gravity"]) == pytest.approx((1 - math.cos(0.03)) ** 2 / (2 * 1e-10), rel=1e-6)


def test_relative_tracks_hold_gravity_along_the_nominal_up(body, fns30, relative30):
    # ground and gravity tilted together by 0.03 rad: E_g vanishes; a world-frame track pays nothing,
    # a pelvis-relative one the nominal-up prior sin^2(0.03) / (2 sigma_up_relative^2)
    theta = LEVEL.copy()
    theta[0] = theta[3] = 0.03
    relative = relative30
    assert float(fns30.gravity(ca.DM(theta))) == pytest.approx(0.0, abs=1e-9)
    assert float(relative.gravity(ca.DM(theta))) == pytest.approx(
        math.sin(0.03) ** 2 / (2 * W30.sigma_up_relative**2), rel=1e-6)


def test_pose_prior_by_hand(body, fns30, fns120):
    q = body.reference_q()
    qbar = q.copy()
    qbar[0:7] += 0.3                 # the root is not held by the prior
    qbar[10] += 0.05                 # one joint coordinate 0.05 off
    assert float(fns30.pose(q, qbar)) == pytest.approx(0.05**2 / (2 * 0.1**2), rel=1e-12)
    assert float(fns120.pose(q, qbar)) == pytest.approx(0.05**2 / (2 * 0.2**2), rel=1e-12)   # (*) at 120 Hz


def test_weights_rescale_as_table_6_1():
    w = Weights().at_rate(120.0)
    assert w.sigma_rf == pytest.approx(0.1) and w.sigma_rtau == pytest.approx(0.02)
    assert w.sigma_pdot == pytest.approx(0.1) and w.sigma_d == pytest.approx(2.0)
    assert w.a_d == pytest.approx(0.5) and w.sigma_dtau["l_knee"] == pytest.approx(0.25)
    assert w.b == 100 and w.sigma_g == 1e-5 and w.sigma_pose == pytest.approx(0.2)


@pytest.mark.slow
def test_assembled_hessian_is_casadis_exact_hessian(body):
    """The assembled exact Hessian against casadi's of the whole energy: the default contact
    constants with the plane through the middle of the sole points, so that the distance
    gate and the touch factor are between 0 and 1 at a quarter of the points and saturated
    at others (the touch factor at 1 at 55 % of them, the gate at 1 at 25 %: the feet
    partly deep in the ground); there the largest entries (3e9-1.4e10) differ by
    1.1e-12-1.7e-12 of the largest (rounding: 0.01-0.02 on entries of 3e9), checked to 1e-11
    (the issue's standard for these tests is 1e-8). The assembly does not depend on the
    contact constants: the case with every gate saturated at the law's gate steepness 100
    and no touch factor (to 1e-12) was removed in session 10 (it built a second set of exact
    blocks, 70 s of the suite under load, for the same assembly)."""
    T = 5
    names = ("pelvis", "l_knee", "r_ankle", "l_toe")
    contact = ContactConstants()
    stage = Stage(body, names, UP, T, 30.0, W30, contact=contact, contact_segments=("l_foot", "r_foot"),
                  hessian="exact", threads=1)
    rng = np.random.default_rng(0)
    q = np.tile(body.reference_q(), (T, 1)) + 0.05 * rng.standard_normal((T, body.n_q))
    q[:, 0] += 0.04 * np.arange(T)
    q[:, 2] -= 0.1 + 0.01 * np.arange(T)     # feet in the ground: contact forces act
    soles = [k for k, seg in enumerate(body.contact_point_segments) if seg in ("l_foot", "r_foot")]
    heights = np.concatenate([np.asarray(body.contact_points(qt))[2, soles] for qt in q])
    offset = float(np.median(heights))
    touch = 0.5 * (1 + np.tanh(-0.5 * contact.touch_zeta * (heights - offset - contact.touch_height)))
    gate = 0.5 * (1 + np.tanh(-0.5 * contact.gate_zeta * (heights - offset)))
    assert np.mean((touch > 0.02) & (touch < 0.98)) > 0.2 and np.mean((gate > 0.02) & (gate < 0.98)) > 0.2  # they act
    assert np.mean(touch >= 0.98) > 0.5 and np.mean(gate >= 0.98) > 0.2      # and saturate elsewhere
    x = stage.pack(q, np.array([0.02, -0.01, offset, 0.01, 0.02, 2.3, 0.7, 0.7]))
    qbar = q + 0.1 * rng.standard_normal(q.shape)
    p = stage.parameters(0.3 * rng.standard_normal((T, 4, 3)), rng.uniform(0.5, 1, (T, 4)), qbar)
    xs, ps = ca.MX.sym("x", stage.n_x), ca.MX.sym("p", stage.n_p)
    f = sum(sequence_energy(stage.fns, *stage._split(xs, ps)).values())
    reference = np.asarray(ca.Function("h", [xs, ps], [ca.hessian(f, xs)[0]])(x, p))
    H = stage.hessian_dense(x, p)
    assert np.abs(H - reference).max() <= 1e-11 * np.abs(reference).max()
    # "projected" = Gauss-Newton + each window's second-order block's positive part, so it is
    # at least as curved as the exact Hessian and as Gauss-Newton (both differences PSD)
    dense = lambda nz: (lambda u: u + np.triu(u, 1).T)(np.asarray(ca.DM(stage.assembly.sparsity, nz).full()))  # noqa: E731
    projected = dense(stage.hessian_nonzeros(x, p, exact="projected"))
    gauss_newton = dense(stage.hessian_nonzeros(x, p, exact=False))
    scale = np.abs(reference).max()
    assert np.linalg.eigvalsh(projected - H).min() >= -1e-10 * scale
    assert np.linalg.eigvalsh(projected - gauss_newton).min() >= -1e-10 * scale
    assert np.abs(projected - H).max() > 1e-6 * scale          # the projection acts here
    # the certificate: the dense exact Newton decrement where H is positive definite, else inf
    lbx, ubx = stage.bounds(np.full(8, -10.0), np.full(8, 10.0))
    g = np.asarray(ca.Function("g", [xs, ps], [ca.gradient(f, xs)])(x, p)).ravel()
    certificate = stage.remaining_decrease(x, p, lbx, ubx, model="exact")
    if np.linalg.eigvalsh(reference).min() > 0:
        assert certificate == pytest.approx(0.5 * g @ np.linalg.solve(reference, g), rel=1e-6)
    else:
        assert certificate == math.inf
