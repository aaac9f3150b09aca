"""Equations of motion of the 12-part body by the generic TMT method (``dynamics.tmt``).

z-space (thesis (2.33)-(2.38)): every segment contributes its CM position ``c_i`` (world,
3) and its world quaternion ``q_i`` (4), with mass matrix blocks ``m_i E`` and
``4 Q(q_i) J_i Q(q_i)^T`` (``J_i = diag(0, I'_i)``, ``I'_i`` the inertia about the CM in
the segment frame), and z-space forces ``f_i`` (world force on the CM) and
``2 Qbar(q_i) (0, tau_i) + 8 Q(qdot_i) J_i Q(qdot_i)^T q_i`` (``tau_i`` the world torque
about the CM, plus the Coriolis term a(z, zdot) (2.38)).

Generalized coordinates: the local chart ``delta`` of :mod:`dynamics.body3d.kinematics`
at the current pose, with generalized velocities ``v``; so ``T = dz/d delta`` and the
convective term are taken at ``delta = 0`` and the unit-norm constraints of the quaternions
never enter the equations (the velocity DOFs are angular velocities, thesis §2.3). The
result is ``Mbar(q) vdot = F(q, v, f_contact, g) + A(q) [root_force; root_torque; tau]``
with ``A`` the map of :func:`actuation`.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics import quaternion as qn
from dynamics import tmt
from dynamics.body3d.coordinates import Coordinates
from dynamics.body3d.kinematics import SegmentPose, point_positions, segment_poses
from dynamics.body3d.skeleton import Skeleton


@dataclass(frozen=True)
class ZSpace:
    """Symbolic z-space quantities at the pose ``q`` in the local chart ``delta``."""

    delta: ca.SX
    poses: dict[str, SegmentPose]
    z: ca.SX
    mass: ca.SX
    cm: list[ca.SX]


def _augmented_inertia(inertia: np.ndarray) -> ca.DM:
    j = np.zeros((4, 4))
    j[1:, 1:] = inertia
    return ca.DM(j)


def z_space(skeleton: Skeleton, coords: Coordinates, q: ca.SX) -> ZSpace:
    """z(delta) and M(z) of all segments at the (unit-quaternion) pose ``q``."""
    delta = ca.SX.sym("delta", coords.n_v)
    poses = segment_poses(skeleton, coords, q, delta)
    blocks, masses, cms = [], [], []
    for seg in skeleton.segments:
        pose = poses[seg.name]
        c = pose.point(seg.mass.com)
        cms.append(c)
        blocks += [c, pose.quaternion]
        Qi = qn.Q(pose.quaternion)
        masses += [seg.mass.mass * ca.DM.eye(3), 4 * Qi @ _augmented_inertia(seg.mass.inertia) @ Qi.T]
    return ZSpace(delta, poses, ca.vertcat(*blocks), ca.diagcat(*masses), cms)


def z_forces(
    skeleton: Skeleton,
    zs: ZSpace,
    zdot: ca.SX,
    contact_points: ca.SX,
    f_contact: ca.SX,
    gravity: ca.SX,
) -> ca.SX:
    """z-space force vector (2.35): gravity on every CM, the contact forces ``f_contact``
    (3 x Nc, world, N) at ``contact_points`` (3 x Nc world positions), the Coriolis terms."""
    index = {seg.name: i for i, seg in enumerate(skeleton.segments)}
    forces = [seg.mass.mass * gravity for seg in skeleton.segments]
    torques = [ca.SX.zeros(3) for _ in skeleton.segments]
    for k, point in enumerate(skeleton.contact_points):
        i = index[point.segment]
        fk = f_contact[:, k]
        forces[i] = forces[i] + fk
        torques[i] = torques[i] + ca.cross(contact_points[:, k] - zs.cm[i], fk)
    parts = []
    for i, seg in enumerate(skeleton.segments):
        quat = zs.poses[seg.name].quaternion
        qdot = zdot[7 * i + 3 : 7 * i + 7]
        Qd = qn.Q(qdot)
        coriolis = 8 * Qd @ _augmented_inertia(seg.mass.inertia) @ Qd.T @ quat
        parts += [forces[i], 2 * qn.Qbar(quat) @ ca.vertcat(0, torques[i]) + coriolis]
    return ca.vertcat(*parts)


def actuation(coords: Coordinates, q: ca.SX, tau: ca.SX, root_force: ca.SX, root_torque: ca.SX) -> ca.SX:
    """Generalized forces (conjugate to ``v``) of the root wrench and the joint torques.

    ``root_force`` (world, at the pelvis origin) enters as is; ``root_torque`` (world) as
    ``R_pelvis^T root_torque``; a ball-joint torque given in the parent frame as
    ``R(q_joint)^T tau`` (child frame, the frame of its angular velocity); hinge torques
    as is.
    """
    parts = [root_force, qn.rotation_matrix(q[3:7]).T @ root_torque]
    for j in coords.ball_joints:
        parts.append(qn.rotation_matrix(q[coords.q_index(j)]).T @ tau[coords.tau_index(j)])
    parts.append(tau[3 * len(coords.ball_joints) :])
    return ca.vertcat(*parts)


def split_actuation(coords: Coordinates, q: ca.SX, generalized: ca.SX) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Inverse of :func:`actuation`: ``(tau, root_force, root_torque)`` from generalized forces."""
    root_force = generalized[0:3]
    root_torque = qn.rotation_matrix(q[3:7]) @ generalized[3:6]
    taus = []
    for j in coords.ball_joints:
        taus.append(qn.rotation_matrix(q[coords.q_index(j)]) @ generalized[coords.v_index(j)])
    taus.append(generalized[6 + 3 * len(coords.ball_joints) :])
    return ca.vertcat(*taus), root_force, root_torque


@dataclass(frozen=True)
class Dynamics:
    """Symbolic dynamics at a pose, all in SX with ``delta`` already set to zero."""

    mass_matrix: ca.SX  # Mbar(q), n_v x n_v
    force: ca.SX  # F(q, v, f_contact, gravity), n_v
    residual: ca.SX  # Mbar vdot - F, n_v: the generalized actuation needed


def _at_zero(delta: ca.SX, *exprs: ca.SX) -> list[ca.SX]:
    return ca.substitute(list(exprs), [delta], [ca.SX.zeros(delta.shape)])


def dynamics(
    skeleton: Skeleton,
    coords: Coordinates,
    q: ca.SX,
    v: ca.SX,
    vdot: ca.SX,
    f_contact: ca.SX,
    gravity: ca.SX,
    with_mass_matrix: bool = True,
) -> Dynamics:
    """TMT equations at ``q`` (unit quaternions). The residual ``T^T (M (T vdot + dT/dt v)
    - f)`` equals ``Mbar vdot - F`` of :func:`dynamics.tmt.equations_of_motion` without
    forming ``Mbar`` (cheaper for inverse dynamics); ``with_mass_matrix=False`` skips
    ``Mbar`` and ``F`` (returned as empty)."""
    zs = z_space(skeleton, coords, q)
    zdot = ca.jtimes(zs.z, zs.delta, v)
    points = point_positions(zs.poses, skeleton.contact_points)
    f = z_forces(skeleton, zs, zdot, points, f_contact, gravity)
    T = tmt.kinematic_jacobian(zs.z, zs.delta)
    zddot = T @ vdot + tmt.convective_acceleration(zs.z, zs.delta, v)
    residual = T.T @ (zs.mass @ zddot - f)
    if not with_mass_matrix:
        (residual,) = _at_zero(zs.delta, residual)
        return Dynamics(ca.SX(0, 0), ca.SX(0, 1), residual)
    eom = tmt.equations_of_motion(zs.z, zs.delta, v, zs.mass, f)
    mass_matrix, force, residual = _at_zero(zs.delta, eom.mass_matrix, eom.force, residual)
    return Dynamics(mass_matrix, force, residual)
