"""Synthetic truth for the contact estimation: a body with locked joints dropped on a plane.

The 12-part body in a fixed pose falls onto the plane n . p = offset and bounces, rocks
and slides under gravity and the contact law of ``dynamics.contact`` with known
parameters, and nothing else (no root forces). With the joints locked the root obeys the
root rows of the body's own equations of motion exactly, Mbar_rr vdot_r = F_r (internal
joint torques do no work on a rigid motion of the whole body), so the sampled motion is a
true solution of the model: the estimation must recover the plane and the law from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from dynamics import quaternion as qn
from dynamics.body3d import Body3D
from dynamics.contact import ContactLaw
from problems.contact.data import Environment
from dynamics.gravity import gravity_vector

ROOT_Q, ROOT_V = 7, 6


@dataclass(frozen=True)
class Drop:
    """Initial conditions: the pose (joints locked there), the root's height of the lowest
    contact point above the plane (m), its linear (m/s, world) and angular (rad/s, pelvis
    frame) velocity, and how long to simulate (s)."""

    pose: np.ndarray
    clearance: float = 0.03
    velocity: tuple[float, float, float] = (0.4, 0.1, 0.0)
    angular_velocity: tuple[float, float, float] = (0.2, -0.3, 0.1)
    duration: float = 1.2


def _root_dynamics(body: Body3D, env: Environment, pose: np.ndarray, up: np.ndarray,
                   law: ContactLaw) -> ca.Function:
    """(root q (7), root v (6)) -> (root qdot, root vdot) with the joints locked at ``pose``."""
    qr, vr = ca.SX.sym("qr", ROOT_Q), ca.SX.sym("vr", ROOT_V)
    q = ca.vertcat(qr, ca.DM(pose[ROOT_Q:]))
    v = ca.vertcat(vr, ca.DM.zeros(body.n_v - ROOT_V))
    nc = len(body.contact_point_names)
    f = law.function(nc)(body.contact_points(q), body.contact_velocities(q, v), ca.DM(env.normal), env.offset,
                         env.kN, env.dN, env.dT) * body.total_mass
    mass_matrix, force = body.equations_of_motion(q, v, f, ca.DM(gravity_vector(up)))
    vdot = ca.solve(mass_matrix[:ROOT_V, :ROOT_V], force[:ROOT_V])
    qdot = body.qdot_from_v(q, v)[:ROOT_Q]
    return ca.Function("root_dynamics", [qr, vr], [qdot, vdot])


def simulate_drop(body: Body3D, env: Environment, drop: Drop, fps: float, up=(0.0, 0.0, 1.0),
                  law: ContactLaw = ContactLaw()) -> tuple[np.ndarray, np.ndarray]:
    """Frame times (s) and poses q (T, n_q) sampled at ``fps`` (DOP853, rtol 1e-10)."""
    up = np.asarray(up, float)
    pose = np.asarray(drop.pose, float).copy()
    heights = np.asarray(body.contact_points(pose)).T @ env.normal - env.offset
    pose[:3] += env.normal * (drop.clearance - heights.min())
    rhs = _root_dynamics(body, env, pose, up, law)

    def f(_t, x):
        x = x.copy()
        x[3:7] /= np.linalg.norm(x[3:7])
        qdot, vdot = rhs(x[:ROOT_Q], x[ROOT_Q:])
        return np.concatenate([np.asarray(qdot).ravel(), np.asarray(vdot).ravel()])

    x0 = np.concatenate([pose[:ROOT_Q], drop.velocity, drop.angular_velocity])
    t = np.arange(int(round(drop.duration * fps)) + 1) / fps
    sol = solve_ivp(f, (0.0, t[-1]), x0, method="DOP853", t_eval=t, rtol=1e-10, atol=1e-10)
    if not sol.success:
        raise RuntimeError(f"drop simulation failed: {sol.message}")
    q = np.tile(pose, (len(t), 1))
    q[:, :ROOT_Q] = sol.y[:ROOT_Q].T
    q[:, 3:7] = qn.hemisphere_continuous(q[:, 3:7] / np.linalg.norm(q[:, 3:7], axis=1, keepdims=True))
    return t, q


def hands_and_feet_pose(body: Body3D) -> np.ndarray:
    """A plank on hands and toes: the upright reference pose pitched 90 deg forward (prone)
    with both shoulders flexed 90 deg (arms straight down to the ground). Dropped with
    :func:`simulate_drop` it comes to rest on the ends of the forearms and the toes, a clip
    in which the hands carry most of the weight (issue 15 item 3)."""
    q = np.asarray(body.reference_q(), float).copy()
    c = np.sqrt(0.5)
    q[3:7] = [c, 0.0, c, 0.0]  # root: +90 deg about +y, the front (+x) faces down
    for offset in body.quaternion_offsets[2:4]:  # shoulders: -90 deg about y, arms along the front
        q[offset:offset + 4] = [c, 0.0, -c, 0.0]
    return q
