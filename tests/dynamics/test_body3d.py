"""The 12-part 3D body: inverse dynamics against MuJoCo, free-flight invariants,
de Leva geometry, root-wrench statics, documented axes, and parameter validation.

MuJoCo (a test dependency) simulates the MJCF export of the same body; its ``mj_inverse``
is an independent implementation of the inverse dynamics (recursive Newton-Euler) that the
package's TMT equations must reproduce. MuJoCo's qpos/qvel are mapped to Body3D's q/v by
joint name; the free and ball joint velocity conventions are the same.
"""

from __future__ import annotations

import math

import casadi as ca
import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynamics.anthropometry import segment_parameters
from dynamics.body3d import Body3D, BodyParams
from dynamics.mjcf import to_mjcf

RNG = np.random.default_rng(20250101)
MJ_RTOL = 1e-6


def random_state(b: Body3D, rng: np.random.Generator, speed: float = 1.0):
    q = rng.standard_normal(b.n_q)
    q = b.normalize_q(q)
    q[0:3] = rng.standard_normal(3)
    q[b.n_q - 8 :] = rng.uniform(-2, 2, 8)
    return q, speed * rng.standard_normal(b.n_v), rng.standard_normal(b.n_v)


def as_np(x) -> np.ndarray:
    return np.array(x, dtype=float)


# ---------------------------------------------------------------- MuJoCo
class MujocoBody:
    """The MJCF export in MuJoCo, with index maps between MuJoCo and Body3D vectors."""

    def __init__(self, b: Body3D):
        self.b = b
        self.model = mujoco.MjModel.from_xml_string(to_mjcf(b))
        self.data = mujoco.MjData(self.model)
        m, c = self.model, b.coordinates
        qmap, vmap = [], []
        for j in range(m.njnt):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
            qa, va = m.jnt_qposadr[j], m.jnt_dofadr[j]
            if name == "root":
                qs, vs = slice(0, 7), slice(0, 6)
            else:
                qs, vs = c.q_index(name), c.v_index(name)
            qmap += [(qa + k, qs.start + k) for k in range(qs.stop - qs.start)]
            vmap += [(va + k, vs.start + k) for k in range(vs.stop - vs.start)]
        self.qmap, self.vmap = np.array(qmap), np.array(vmap)
        self.body_id = {s: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, s) for s in b.segment_names}

    def to_mj_v(self, v: np.ndarray) -> np.ndarray:
        out = np.zeros(self.model.nv)
        out[self.vmap[:, 0]] = v[self.vmap[:, 1]]
        return out

    def set_state(self, q, v, vdot=None, gravity=(0.0, 0.0, -9.81)):
        d = self.data
        self.model.opt.gravity[:] = gravity
        d.qpos[self.qmap[:, 0]] = q[self.qmap[:, 1]]
        d.qvel[:] = self.to_mj_v(v)
        d.qacc[:] = self.to_mj_v(np.zeros(self.b.n_v) if vdot is None else vdot)

    def inverse(self, q, v, vdot, f_contact, gravity) -> np.ndarray:
        """Generalized actuation MuJoCo needs: qfrc_inverse minus the generalized contact forces."""
        m, d = self.model, self.data
        self.set_state(q, v, vdot, gravity)
        mujoco.mj_inverse(m, d)
        points = as_np(self.b.contact_points(q))
        external = np.zeros(m.nv)
        for k, seg in enumerate(self.b.contact_point_segments):
            mujoco.mj_applyFT(
                m, d, f_contact[:, k].copy(), np.zeros(3), points[:, k].copy(), self.body_id[seg], external
            )
        return d.qfrc_inverse - external

    def site_ids(self, names):
        return [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, n) for n in names]


@pytest.fixture(scope="module")
def mj_male(body) -> MujocoBody:
    return MujocoBody(body)


@pytest.fixture(scope="module")
def mj_female(female_body) -> MujocoBody:
    return MujocoBody(female_body)


def random_contact_forces(b: Body3D, rng) -> np.ndarray:
    active = rng.random(len(b.contact_point_names)) < 0.3
    return 100.0 * rng.standard_normal((3, len(b.contact_point_names))) * active


@pytest.mark.parametrize("which", ["male", "female"])
def test_inverse_dynamics_matches_mujoco(which, body, female_body, mj_male, mj_female):
    b, mj = (body, mj_male) if which == "male" else (female_body, mj_female)
    assert (mj.model.nq, mj.model.nv, mj.model.nbody) == (35, 29, 13)
    rng = np.random.default_rng(7 if which == "male" else 8)
    worst = 0.0
    for _ in range(20):
        q, v, vdot = random_state(b, rng, speed=2.0)
        gravity = rng.standard_normal(3) + np.array([0.0, 0.0, -9.81])
        fc = random_contact_forces(b, rng)
        tau, rf, rt = (as_np(x).ravel() for x in b.inverse_dynamics(q, v, vdot, fc, gravity))
        mine = mj.to_mj_v(as_np(b.actuation(q, tau, rf, rt)).ravel())
        theirs = mj.inverse(q, v, vdot, fc, gravity)
        scale = np.abs(theirs).max()
        assert scale > 10.0
        np.testing.assert_allclose(mine, theirs, rtol=MJ_RTOL, atol=MJ_RTOL * scale)
        worst = max(worst, np.abs(mine - theirs).max() / scale)
    assert worst < MJ_RTOL


def test_kinematics_and_mass_matrix_match_mujoco(body, mj_male):
    b, mj = body, mj_male
    m, d = mj.model, mj.data
    rng = np.random.default_rng(11)
    lm_ids, cp_ids = mj.site_ids(b.landmark_names), mj.site_ids(b.contact_point_names)
    for _ in range(8):
        q, v, _ = random_state(b, rng, speed=2.0)
        mj.set_state(q, v)
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(as_np(b.landmarks(q)), d.site_xpos[lm_ids].T, atol=1e-12)
        np.testing.assert_allclose(as_np(b.contact_points(q)), d.site_xpos[cp_ids].T, atol=1e-12)
        cdot = as_np(b.contact_velocities(q, v))
        pdot = as_np(b.landmark_velocities(q, v))
        res = np.zeros(6)
        for ids, mine in ((cp_ids, cdot), (lm_ids, pdot)):
            for k, sid in enumerate(ids):
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, sid, res, 0)
                np.testing.assert_allclose(mine[:, k], res[3:], atol=1e-11)
        positions, rotations = (as_np(x) for x in b.segment_frames(q))
        cm_vel, omega = (as_np(x) for x in b.segment_velocities(q, v))
        for i, seg in enumerate(b.segment_names):
            bid = mj.body_id[seg]
            np.testing.assert_allclose(positions[:, i], d.xipos[bid], atol=1e-12)
            np.testing.assert_allclose(rotations[:, 3 * i : 3 * i + 3], d.xmat[bid].reshape(3, 3), atol=1e-12)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, bid, res, 0)
            np.testing.assert_allclose(omega[:, i], res[:3], atol=1e-11)
            # MuJoCo's body velocity is at the body's CM frame (xipos) for mjOBJ_BODY
            np.testing.assert_allclose(cm_vel[:, i], res[3:], atol=1e-11)
        full = np.zeros((m.nv, m.nv))  # MuJoCo's mass matrix, column by column: v = 0, g = 0
        for k in range(m.nv):
            mj.set_state(q, np.zeros(b.n_v), gravity=(0.0, 0.0, 0.0))
            d.qacc[:] = np.eye(m.nv)[k]
            mujoco.mj_inverse(m, d)
            full[:, k] = d.qfrc_inverse
        mass, _ = b.equations_of_motion(q, v, np.zeros((3, len(b.contact_point_names))), [0, 0, -9.81])
        ours = np.zeros((m.nv, m.nv))
        ours[np.ix_(mj.vmap[:, 0], mj.vmap[:, 0])] = as_np(mass)[np.ix_(mj.vmap[:, 1], mj.vmap[:, 1])]
        np.testing.assert_allclose(ours, full, rtol=1e-10, atol=1e-10 * np.abs(full).max())
    assert math.isclose(float(np.sum(m.body_mass)), b.total_mass, rel_tol=1e-14)


def test_residual_form_equals_tmt_equations(body):
    """inverse_dynamics (T^T(M zddot - f)) against Mbar vdot - F of tmt.equations_of_motion,
    and forward_dynamics inverts it."""
    b = body
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v, vdot = random_state(b, rng)
        fc, g = random_contact_forces(b, rng), np.array([0.1, 0.2, -9.81])
        tau, rf, rt = b.inverse_dynamics(q, v, vdot, fc, g)
        gen = as_np(b.actuation(q, tau, rf, rt)).ravel()
        mass, force = (as_np(x) for x in b.equations_of_motion(q, v, fc, g))
        np.testing.assert_allclose(gen, mass @ vdot - force.ravel(), atol=1e-9 * np.abs(gen).max())
        back = as_np(b.forward_dynamics(q, v, tau, rf, rt, fc, g)).ravel()
        np.testing.assert_allclose(back, vdot, atol=1e-9)


def test_functions_renormalise_quaternions(body):
    b = body
    rng = np.random.default_rng(5)
    q, v, vdot = random_state(b, rng)
    scaled = q.copy()
    for o in b.quaternion_offsets:
        scaled[o : o + 4] *= rng.uniform(0.5, 2.0)
    fc, g = random_contact_forces(b, rng), np.array([0, 0, -9.81])
    for a, c in zip(b.inverse_dynamics(q, v, vdot, fc, g), b.inverse_dynamics(scaled, v, vdot, fc, g)):
        np.testing.assert_allclose(as_np(a), as_np(c), rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(as_np(b.landmarks(scaled)), as_np(b.landmarks(q)), atol=1e-14)
    np.testing.assert_allclose(b.normalize_q(scaled), q, atol=1e-15)
    # casadi columns, several frames at once
    twice = scaled.copy()
    for o in b.quaternion_offsets:
        twice[o : o + 4] *= 3.0
    cols = b.normalize_q(ca.DM(np.stack([scaled, twice], axis=1)))
    np.testing.assert_allclose(np.stack([q, q], axis=1), as_np(cols), atol=1e-15)


def test_qdot_v_round_trip(body):
    b = body
    q, v, _ = random_state(b, np.random.default_rng(9))
    qdot = as_np(b.qdot_from_v(q, v)).ravel()
    for o in b.quaternion_offsets:  # tangent to the unit sphere (2.56)
        assert abs(q[o : o + 4] @ qdot[o : o + 4]) < 1e-14
    np.testing.assert_allclose(as_np(b.v_from_qdot(q, qdot)).ravel(), v, atol=1e-14)
    scaled = q.copy()
    scaled[3:7] *= 2.5  # exact inverses for non-unit quaternions too
    back = as_np(b.v_from_qdot(scaled, b.qdot_from_v(scaled, v))).ravel()
    np.testing.assert_allclose(back, v, atol=1e-14)
    # landmarks move with qdot: central difference along q + h qdot
    h = 1e-6
    fd = (as_np(b.landmarks(q + h * qdot)) - as_np(b.landmarks(q - h * qdot))) / (2 * h)
    np.testing.assert_allclose(fd, as_np(b.landmark_velocities(q, v)), atol=1e-7)


# ---------------------------------------------------------------- free flight
@pytest.mark.slow
def test_free_flight_conserves_momentum_and_energy(body):
    b = body
    rng = np.random.default_rng(21)
    q0, _, _ = random_state(b, rng)
    v0 = rng.standard_normal(b.n_v)
    v0[0:6] *= 3.0  # tumbling: fast root spin and drift
    n_c = len(b.contact_point_names)
    zeros = (np.zeros(23), np.zeros(3), np.zeros(3), np.zeros((3, n_c)), np.zeros(3))

    def rhs(_t, y):
        q, v = y[: b.n_q], y[b.n_q :]
        qdot = as_np(b.qdot_from_v(q, v)).ravel()
        vdot = as_np(b.forward_dynamics(q, v, *zeros)).ravel()
        return np.concatenate([qdot, vdot])

    def invariants(y):
        q, v = y[: b.n_q], y[b.n_q :]
        lin, ang = b.momentum(q, v)
        return as_np(lin).ravel(), as_np(ang).ravel(), float(b.kinetic_energy(q, v))

    y = np.concatenate([q0, v0])
    p0, l0, e0 = invariants(y)
    # kinetic energy is 1/2 v^T Mbar v
    mass, _ = b.equations_of_motion(q0, v0, zeros[3], zeros[4])
    assert math.isclose(e0, 0.5 * v0 @ as_np(mass) @ v0, rel_tol=1e-12)
    worst = np.zeros(3)
    for k in range(10):  # 1 s in 0.1 s pieces, quaternions renormalised between pieces
        sol = solve_ivp(rhs, (0.1 * k, 0.1 * (k + 1)), y, method="DOP853", rtol=1e-12, atol=1e-12)
        assert sol.success
        y = sol.y[:, -1].copy()
        y[: b.n_q] = b.normalize_q(y[: b.n_q])
        p, l, e = invariants(y)
        worst = np.maximum(
            worst,
            [np.linalg.norm(p - p0) / np.linalg.norm(p0), np.linalg.norm(l - l0) / np.linalg.norm(l0), abs(e - e0) / e0],
        )
    assert np.all(worst < 1e-8), worst
    # the body really moved: the pose changed a lot
    assert np.linalg.norm(y[: b.n_q] - q0) > 1.0


# ---------------------------------------------------------------- geometry
def distance(P, names, a, b):
    return float(np.linalg.norm(P[:, names.index(a)] - P[:, names.index(b)]))


def test_reference_landmarks_match_de_leva(body):
    b = body
    P = as_np(b.landmarks(b.reference_q()))
    n = b.landmark_names
    seg = segment_parameters(1.76, 80.0, "male")
    for side in "lr":
        assert math.isclose(distance(P, n, f"{side}_hip", f"{side}_knee"), seg["thigh"].length, rel_tol=1e-12)
        assert math.isclose(distance(P, n, f"{side}_knee", f"{side}_ankle"), seg["shank"].length, rel_tol=1e-12)
        assert math.isclose(distance(P, n, f"{side}_shoulder", f"{side}_elbow"), seg["upper_arm"].length, rel_tol=1e-12)
        assert math.isclose(distance(P, n, f"{side}_elbow", f"{side}_wrist"), seg["forearm"].length, rel_tol=1e-12)
        assert math.isclose(distance(P, n, f"{side}_heel", f"{side}_toe"), seg["foot"].length, rel_tol=1e-12)
    assert math.isclose(distance(P, n, "neck", "head"), seg["head_neck"].length, rel_tol=1e-12)
    assert math.isclose(distance(P, n, "pelvis", "lumbar"), seg["lower_trunk"].length, rel_tol=1e-12)
    assert math.isclose(distance(P, n, "pelvis", "neck"), seg["trunk"].length, rel_tol=2e-3)  # parts vs printed trunk
    assert math.isclose(b.total_mass, 80.0, rel_tol=1e-14)
    # reference pose: upright, feet flat on z = 0, toes along +x, left = +y
    for side, sign in (("l", 1), ("r", -1)):
        heel, toe = P[:, n.index(f"{side}_heel")], P[:, n.index(f"{side}_toe")]
        assert abs(heel[2]) < 1e-14 and abs(toe[2]) < 1e-14 and toe[0] > heel[0] + 0.2
        assert sign * P[1, n.index(f"{side}_hip")] > 0.05 and sign * P[1, n.index(f"{side}_shoulder")] > 0.1
    assert P[2, n.index("head")] > P[2, n.index("neck")] > P[2, n.index("lumbar")] > P[2, n.index("pelvis")]
    assert np.allclose(P[0:2, [n.index(k) for k in ("pelvis", "lumbar", "neck", "head")]], 0.0)
    C = as_np(b.contact_points(b.reference_q()))
    foot_points = [i for i, s in enumerate(b.contact_point_segments) if s.endswith("foot")]
    assert len(foot_points) == 8 and np.all(np.abs(C[2, foot_points]) < 1e-14)
    assert len(b.contact_point_names) == 10 * 8 + 2 * 4
    assert np.all(np.delete(C[2], foot_points) > 0.05)  # rings above the ground


def test_female_mass_renormalised_and_lengths_override(female_body):
    b = female_body
    assert math.isclose(b.total_mass, 61.0, rel_tol=1e-14)
    P = as_np(b.landmarks(b.reference_q()))
    n = b.landmark_names
    assert math.isclose(distance(P, n, "l_hip", "l_knee"), 0.41, rel_tol=1e-12)
    assert math.isclose(distance(P, n, "r_knee", "r_ankle"), 0.39, rel_tol=1e-12)
    assert math.isclose(distance(P, n, "l_shoulder", "l_elbow"), 0.29, rel_tol=1e-12)
    assert math.isclose(distance(P, n, "l_hip", "r_hip"), 0.17, rel_tol=1e-12)
    assert math.isclose(distance(P, n, "pelvis", "neck"), 0.55, rel_tol=1e-12)
    nominal = Body3D(BodyParams(1.65, 61.0, "female"))
    thigh = b.skeleton.segment("l_thigh").mass
    thigh0 = nominal.skeleton.segment("l_thigh").mass
    assert math.isclose(thigh.mass, thigh0.mass, rel_tol=1e-14)  # mass from body mass only
    ratio = (0.41 / segment_parameters(1.65, 61.0, "female")["thigh"].length) ** 2
    np.testing.assert_allclose(thigh.inertia, thigh0.inertia * ratio, rtol=1e-12)  # inertia with length^2


def test_hinge_axes_as_documented(body):
    b = body
    n = b.landmark_names
    q0 = b.reference_q()
    P0 = as_np(b.landmarks(q0))
    C0 = as_np(b.contact_points(q0))

    def moved(joint, angle):
        q = q0.copy()
        q[b.coordinates.q_index(joint)] = angle
        return as_np(b.landmarks(q)), as_np(b.contact_points(q))

    for side in "lr":
        P, _ = moved(f"{side}_elbow", 0.3)
        assert P[0, n.index(f"{side}_wrist")] > P0[0, n.index(f"{side}_wrist")] + 0.05  # hand forward
        P, _ = moved(f"{side}_knee", 0.3)
        assert P[0, n.index(f"{side}_ankle")] < P0[0, n.index(f"{side}_ankle")] - 0.05  # foot backward
        P, _ = moved(f"{side}_ankle_flex", 0.3)
        assert P[2, n.index(f"{side}_toe")] > P0[2, n.index(f"{side}_toe")] + 0.05  # toes up
        _, C = moved(f"{side}_ankle_pron", 0.2)
        lat = b.contact_point_names.index(f"{side}_foot_heel_lateral")
        med = b.contact_point_names.index(f"{side}_foot_heel_medial")
        assert C[2, lat] > C0[2, lat] + 0.002 and C[2, med] < C0[2, med] - 0.002  # sole turns outward


# ---------------------------------------------------------------- root wrench
def test_root_wrench_standing_still(body):
    b = body
    q = b.reference_q()
    zeros29 = np.zeros(b.n_v)
    n_c = len(b.contact_point_names)
    g = np.array([0.0, 0.0, -9.81])
    mg = b.total_mass * 9.81
    positions, _ = b.segment_frames(q)
    masses = np.array([s.mass.mass for s in b.skeleton.segments])
    com = as_np(positions) @ masses / masses.sum()
    tau, rf, rt = (as_np(x).ravel() for x in b.inverse_dynamics(q, zeros29, zeros29, np.zeros((3, n_c)), g))
    np.testing.assert_allclose(rf, [0, 0, mg], rtol=1e-13)
    np.testing.assert_allclose(rt, np.cross(com - q[0:3], [0, 0, mg]), atol=1e-12)
    # knee holds the foot, whose CM is ahead of the knee: extension torque -m_foot g x_cm
    foot = b.skeleton.segment("l_foot").mass
    assert math.isclose(tau[b.joint_torque_names.index("l_knee")], -foot.mass * 9.81 * foot.com[0], rel_tol=1e-12)

    # feet carry m g with the centre of pressure under the CoM: no root wrench is needed
    feet = [i for i, s in enumerate(b.contact_point_segments) if s.endswith("foot")]
    C = as_np(b.contact_points(q))[:, feet]
    A = np.vstack([np.ones(len(feet)), C[0], C[1]])
    w0 = np.full(len(feet), 1.0 / len(feet))
    w = w0 + A.T @ np.linalg.solve(A @ A.T, np.array([1.0, com[0], com[1]]) - A @ w0)
    assert np.all(w > 0)
    fc = np.zeros((3, n_c))
    fc[2, feet] = mg * w
    tau2, rf2, rt2 = (as_np(x).ravel() for x in b.inverse_dynamics(q, zeros29, zeros29, fc, g))
    assert np.linalg.norm(rf2) < 1e-10 * mg and np.linalg.norm(rt2) < 1e-10 * mg
    # Without contact the joints hold the feet (CMs ahead of the ankles): |tau| = m_foot g x.
    # With the feet loaded symmetrically under the CoM, each foot's contact moment about its
    # ankle equals its weight's (x_CoP = 2 m_foot x_foot / m), and every other CM lies on
    # the vertical through its joints: no joint torque at all.
    assert np.abs(tau).max() > 0.5
    np.testing.assert_allclose(tau2, 0.0, atol=1e-12 * mg)


def test_root_wrench_static_balance_any_pose(body):
    """At rest (v = vdot = 0) in any pose the root wrench balances gravity and contact."""
    b = body
    rng = np.random.default_rng(13)
    zeros29 = np.zeros(b.n_v)
    masses = np.array([s.mass.mass for s in b.skeleton.segments])
    for _ in range(3):
        q, _, _ = random_state(b, rng)
        g = rng.standard_normal(3)
        fc = random_contact_forces(b, rng)
        _, rf, rt = (as_np(x).ravel() for x in b.inverse_dynamics(q, zeros29, zeros29, fc, g))
        com = as_np(b.segment_frames(q)[0]) @ masses / masses.sum()
        C = as_np(b.contact_points(q))
        np.testing.assert_allclose(rf, -b.total_mass * g - fc.sum(axis=1), atol=1e-9)
        moment = np.cross(com - q[0:3], b.total_mass * g) + np.cross(C.T - q[0:3], fc.T).sum(axis=0)
        np.testing.assert_allclose(rt, -moment, atol=1e-9)


# ---------------------------------------------------------------- names and validation
def test_names_and_sizes(body):
    b = body
    assert (b.n_q, b.n_v, len(b.q_names), len(b.v_names)) == (35, 29, 35, 29)
    assert len(b.segment_names) == 12 and len(b.joint_torque_names) == 23
    assert len(b.landmark_names) == 22 and b.quaternion_offsets == (3, 7, 11, 15, 19, 23)
    for name in ("l_hip_x", "l_knee", "r_ankle_pron", "lumbar_z", "r_shoulder_y", "l_elbow"):
        assert name in b.joint_torque_names
    assert b.inverse_dynamics.name_out() == ["tau", "root_force", "root_torque"]
    assert b.inverse_dynamics.name_in() == ["q", "v", "vdot", "f_contact", "gravity"]
    assert b.segment_frames.size_out(1) == (3, 36)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(height_m=-1.7, mass_kg=70.0), "height_m"),
        (dict(height_m=1.7, mass_kg=-70.0), "mass_kg"),
        (dict(height_m=1.7, mass_kg=0.0), "mass_kg"),
        (dict(height_m=float("nan"), mass_kg=70.0), "height_m"),
        (dict(height_m=1.7, mass_kg=70.0, sex="other"), "sex"),
        (dict(height_m=1.7, mass_kg=70.0, lengths={"tail": 0.3}), "unknown segment"),
        (dict(height_m=1.7, mass_kg=70.0, lengths={"thigh": -0.3}), "thigh"),
        (dict(height_m=1.7, mass_kg=70.0, lengths={"trunk": 0.5, "mid_trunk": 0.1}), "trunk"),
    ],
)
def test_bad_params_raise(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BodyParams(**kwargs)


def test_mjcf_is_plain_inertia(body, mj_male):
    m = mj_male.model
    assert np.all(m.dof_armature == 0) and np.all(m.dof_damping == 0) and np.all(m.dof_frictionloss == 0)
    assert np.all(m.jnt_limited == 0) and np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    assert m.nu == 0


def test_foot_landmark_heights_move_only_the_landmarks():
    """heel/toe/mtp heights lift those landmarks off the sole along the foot's z axis and
    change nothing else (contact points, masses, other landmarks)."""
    plain = Body3D(BodyParams(1.75, 70.0))
    lifted = Body3D(BodyParams(1.75, 70.0, lengths={"heel_height": 0.05, "toe_height": 0.02, "mtp_height": 0.03}))
    q = plain.reference_q()
    P0, P1 = np.asarray(plain.landmarks(q)), np.asarray(lifted.landmarks(q))
    names = list(plain.landmark_names)
    expected = {"heel": 0.05, "toe": 0.02, "mtp": 0.03}
    for i, name in enumerate(names):
        lift = expected.get(name.split("_", 1)[-1], 0.0) if name[:2] in ("l_", "r_") else 0.0
        assert np.allclose(P1[:, i] - P0[:, i], [0.0, 0.0, lift], atol=1e-12), name
    assert np.allclose(np.asarray(plain.contact_points(q)), np.asarray(lifted.contact_points(q)), atol=1e-12)
    assert lifted.total_mass == pytest.approx(plain.total_mass, rel=1e-14)
    with pytest.raises(ValueError, match="heel_height"):
        BodyParams(1.75, 70.0, lengths={"heel_height": -0.01})
