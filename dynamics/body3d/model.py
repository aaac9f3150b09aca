"""``Body3D``: the 12-part, 23-DOF (+6 root DOF) body of thesis ch. 5/6 as named
casadi Functions.

See :mod:`dynamics.body3d.skeleton` for the reference pose, segment frames, hinge axes,
landmarks and contact points, and :mod:`dynamics.body3d.coordinates` for ``q``, ``v`` and
the joint-torque vector. Every Function is built once in SX (so it is cheap to map over
frames and can be called with SX, MX, DM or numpy arguments) and renormalises the
quaternions of its ``q`` input before use (thesis ch. 6: "quaternions renormalised before
use"); the result therefore does not depend on the quaternions' norms. The exceptions are
``qdot_from_v`` and ``v_from_qdot``, which relate rates of ``q`` exactly as given.

Dynamics (thesis (5.1)-(5.3), (5.8), (5.9)): by the TMT method
(:mod:`dynamics.body3d.equations`) with angular velocities as velocity DOFs,

    Mbar(q) vdot = F(q, v, f_contact, gravity) + A(q) [root_force; root_torque; tau],

where F holds gravity, the contact forces and the Coriolis/centrifugal terms, and A maps
the root wrench (``root_force`` in the world frame acting at the pelvis origin,
``root_torque`` in the world frame) and the joint torques (ball joints: torque vector in
the parent segment frame acting on the child; hinges: about the hinge axis) to
generalized forces. With the root wrench the body is fully actuated, so
``inverse_dynamics`` gives ``(tau, root_force, root_torque)`` in closed form (5.9).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dynamics import quaternion as qn
from dynamics.body3d import equations
from dynamics.body3d.coordinates import Coordinates
from dynamics.body3d.kinematics import point_positions, segment_poses
from dynamics.body3d.params import BodyParams
from dynamics.body3d.skeleton import SEGMENT_NAMES, build_skeleton


def _sym(name: str, *shape: int) -> ca.SX:
    return ca.SX.sym(name, *shape)


class Body3D:
    """The body of one subject (:class:`BodyParams`) as named casadi Functions.

    Attributes:
        params: the :class:`BodyParams` it was built from.
        skeleton: segments, joints, landmarks and contact points as numbers.
        segment_names (12), q_names (n_q = 35), v_names (n_v = 29),
        joint_torque_names (23), landmark_names (22), contact_point_names (88):
            orderings of the Function inputs and outputs.
        contact_point_segments: the segment of each contact point.
        quaternion_offsets: start index in ``q`` of each of the 6 quaternions.
        total_mass: kg (= ``params.mass_kg``).

    Functions (inputs -> outputs; ``Nc = len(contact_point_names)``):
        landmarks(q) -> P                                 3 x 22 world positions (m)
        landmark_velocities(q, v) -> Pdot                 3 x 22 (m/s)
        contact_points(q) -> C                            3 x Nc (m)
        contact_velocities(q, v) -> Cdot                  3 x Nc (m/s)
        segment_frames(q) -> (positions, rotations)       CMs 3 x 12; [R_1 ... R_12] 3 x 36
                                                          (segment-to-world rotations)
        segment_velocities(q, v) -> (cm_velocities, angular_velocities)  3 x 12 each, world
        qdot_from_v(q, v) -> qdot, v_from_qdot(q, qdot) -> v   (q as given; exact inverses)
        inverse_dynamics(q, v, vdot, f_contact, gravity) -> (tau, root_force, root_torque)
            f_contact: 3 x Nc world forces (N) at the contact points; gravity: 3 (m/s^2).
            tau: 23 (module docstring); root_force (N, world) and root_torque (N m,
            world, about the pelvis origin = the hip-joint midpoint, ``q[0:3]``): the
            wrench on the pelvis the motion needs besides gravity, contact and tau.
        equations_of_motion(q, v, f_contact, gravity) -> (mass_matrix, force)
            Mbar (n_v x n_v) and F (n_v) of the equation above.
        actuation(q, tau, root_force, root_torque) -> generalized   A(q) [...], n_v
        forward_dynamics(q, v, tau, root_force, root_torque, f_contact, gravity) -> vdot
        momentum(q, v) -> (linear, angular)      kg m/s; kg m^2/s about the world origin
        kinetic_energy(q, v) -> energy           J
    """

    def __init__(self, params: BodyParams):
        if not isinstance(params, BodyParams):
            raise TypeError(f"params must be a BodyParams, got {type(params).__name__}")
        self.params = params
        self.skeleton = build_skeleton(params)
        self.coordinates = Coordinates.of(self.skeleton)
        c = self.coordinates
        self.segment_names: tuple[str, ...] = SEGMENT_NAMES
        self.n_q, self.n_v = c.n_q, c.n_v
        self.q_names, self.v_names = c.q_names, c.v_names
        self.joint_torque_names = c.joint_torque_names
        self.quaternion_offsets = c.quaternion_offsets
        self.landmark_names = tuple(p.name for p in self.skeleton.landmarks)
        self.contact_point_names = tuple(p.name for p in self.skeleton.contact_points)
        self.contact_point_segments = tuple(p.segment for p in self.skeleton.contact_points)
        self.total_mass = float(sum(s.mass.mass for s in self.skeleton.segments))
        self._build()

    # ------------------------------------------------------------------ helpers
    def normalize_q(self, q):
        """Quaternions of ``q`` divided by their norms; numpy ``(..., n_q)`` or casadi
        ``n_q x T`` (see :meth:`Coordinates.normalize_q`)."""
        return self.coordinates.normalize_q(q)

    def reference_q(self, position=(0.0, 0.0, None)) -> np.ndarray:
        """``q`` of the reference pose (identity quaternions, zero hinges). The default
        root position puts the soles on z = 0 (pelvis origin at leg length + ankle height)."""
        q = np.zeros(self.n_q)
        for o in self.quaternion_offsets:
            q[o] = 1.0
        x, y, z = position
        if z is None:
            seg = self.skeleton.segment
            z = -(seg("l_shank").anchor[2] + seg("l_foot").anchor[2]) + self.skeleton.dimensions.geometry["ankle_height"]
        q[0:3] = (x, y, z)
        return q

    # ------------------------------------------------------------------ Functions
    def _build(self) -> None:
        c, sk = self.coordinates, self.skeleton
        nc = len(sk.contact_points)
        q, v, qdot = _sym("q", c.n_q), _sym("v", c.n_v), _sym("qdot", c.n_q)
        vdot, fc, grav = _sym("vdot", c.n_v), _sym("f_contact", 3, nc), _sym("gravity", 3)
        tau, rf, rt = _sym("tau", c.n_tau), _sym("root_force", 3), _sym("root_torque", 3)
        qu = c.normalize_q(q)
        delta = _sym("delta", c.n_v)
        poses = segment_poses(sk, c, qu, delta)
        zero = [ca.SX.zeros(c.n_v)]

        def at_zero(*exprs):
            return ca.substitute(list(exprs), [delta], zero)

        def rate(expr):
            (out,) = at_zero(ca.jtimes(expr, delta, v))
            return out

        P = point_positions(poses, sk.landmarks)
        C = point_positions(poses, sk.contact_points)
        cms = ca.horzcat(*(poses[s.name].point(s.mass.com) for s in sk.segments))
        quats = ca.horzcat(*(poses[s.name].quaternion for s in sk.segments))
        P0, C0, cms0, quats0 = at_zero(P, C, cms, quats)
        rotations = ca.horzcat(*(qn.rotation_matrix(quats0[:, i]) for i in range(len(sk.segments))))
        cm_vel = rate(cms)
        quat_rate = rate(quats)
        omegas = ca.horzcat(
            *(qn.world_angular_velocity(quats0[:, i], quat_rate[:, i]) for i in range(len(sk.segments)))
        )

        F = ca.Function
        self.landmarks = F("landmarks", [q], [P0], ["q"], ["P"])
        self.landmark_velocities = F("landmark_velocities", [q, v], [rate(P)], ["q", "v"], ["Pdot"])
        self.contact_points = F("contact_points", [q], [C0], ["q"], ["C"])
        self.contact_velocities = F("contact_velocities", [q, v], [rate(C)], ["q", "v"], ["Cdot"])
        self.segment_frames = F("segment_frames", [q], [cms0, rotations], ["q"], ["positions", "rotations"])
        self.segment_velocities = F(
            "segment_velocities", [q, v], [cm_vel, omegas], ["q", "v"], ["cm_velocities", "angular_velocities"]
        )
        self.qdot_from_v = F("qdot_from_v", [q, v], [c.qdot_from_v(q, v)], ["q", "v"], ["qdot"])
        self.v_from_qdot = F("v_from_qdot", [q, qdot], [c.v_from_qdot(q, qdot)], ["q", "qdot"], ["v"])

        linear, angular, energy = 0, 0, 0
        for i, seg in enumerate(sk.segments):
            m, inertia = seg.mass.mass, ca.DM(seg.mass.inertia)
            R = rotations[:, 3 * i : 3 * i + 3]
            w = omegas[:, i]
            p = m * cm_vel[:, i]
            linear = linear + p
            angular = angular + ca.cross(cms0[:, i], p) + R @ inertia @ (R.T @ w)
            w_body = R.T @ w
            energy = energy + 0.5 * m * ca.dot(cm_vel[:, i], cm_vel[:, i]) + 0.5 * ca.dot(w_body, inertia @ w_body)
        self.momentum = F("momentum", [q, v], [linear, angular], ["q", "v"], ["linear", "angular"])
        self.kinetic_energy = F("kinetic_energy", [q, v], [energy], ["q", "v"], ["energy"])

        inverse = equations.dynamics(sk, c, qu, v, vdot, fc, grav, with_mass_matrix=False)
        outs = equations.split_actuation(c, qu, inverse.residual)
        self.inverse_dynamics = F(
            "inverse_dynamics",
            [q, v, vdot, fc, grav],
            list(outs),
            ["q", "v", "vdot", "f_contact", "gravity"],
            ["tau", "root_force", "root_torque"],
        )
        eom = equations.dynamics(sk, c, qu, v, ca.SX.zeros(c.n_v), fc, grav)
        self.equations_of_motion = F(
            "equations_of_motion",
            [q, v, fc, grav],
            [eom.mass_matrix, eom.force],
            ["q", "v", "f_contact", "gravity"],
            ["mass_matrix", "force"],
        )
        gen = equations.actuation(c, qu, tau, rf, rt)
        self.actuation = F(
            "actuation", [q, tau, rf, rt], [gen], ["q", "tau", "root_force", "root_torque"], ["generalized"]
        )
        # MX with a sparse QR solve: a symbolic 29 x 29 solve in SX would be far larger.
        names = ["q", "v", "tau", "root_force", "root_torque", "f_contact", "gravity"]
        args = [ca.MX.sym(n, s.sparsity()) for n, s in zip(names, (q, v, tau, rf, rt, fc, grav))]
        mq, mv, mtau, mrf, mrt, mfc, mgrav = args
        mass_matrix, force = self.equations_of_motion(mq, mv, mfc, mgrav)
        rhs = force + self.actuation(mq, mtau, mrf, mrt)
        vdot_expr = ca.solve(mass_matrix, rhs, "qr")
        self.forward_dynamics = F("forward_dynamics", args, [vdot_expr], names, ["vdot"])
