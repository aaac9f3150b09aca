"""Generic assembly of a planar hybrid walker into named CasADi Functions.

A walker model (anthropomorphic, kneed) describes itself with a ``WalkerDescription``:
its rigid parts and their poses as expressions of the generalized coordinates, the joint
torques, the feet, the toe-off impulse and the leg relabelling at heel strike. This module
turns a description into the Functions every later layer uses, all through
``dynamics.tmt``, so both walkers share one implementation of the equations of motion,
the impact map and the joint-limit treatment.

Conventions (both walkers): slope frame with x forward along the slope and y along the
slope normal; the slope ``gamma`` is positive uphill, so gravity in this frame is
g (-sin gamma, -cos gamma). Angles are counter-clockwise from the slope normal. The
origin is the stance-foot contact point when the stance foot's reference angle is zero;
feet are circles that roll without slip, so the stance-foot centre is at
(-R * foot_angle, R). Masses are fractions of total body mass (total mass 1), so
forces, torques and impulses are per unit body mass.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from dynamics import planar, tmt
from dynamics.planar import PlanarPart, PlanarPose


@dataclass(frozen=True)
class JointTorque:
    """A torque ``torque`` (N m per unit mass) acting +torque on part ``on`` and
    -torque on part ``against`` (None: reacted by the ground)."""

    name: str
    torque: ca.SX
    on: int
    against: int | None


@dataclass(frozen=True)
class WalkerDescription:
    """Everything the generic assembly needs from one walker model (symbolic, in SX)."""

    name: str
    coordinate_names: tuple[str, ...]
    control_names: tuple[str, ...]
    parts: tuple[PlanarPart, ...]
    poses: Callable[[ca.SX], list[PlanarPose]]
    part_relabel: tuple[int, ...]
    coordinate_relabel: tuple[int, ...]
    joint_torques: Callable[[ca.SX, ca.SX, ca.SX], list[JointTorque]]
    elastic_energy: Callable[[ca.SX, ca.SX], ca.SX]
    stance_foot_centre: Callable[[ca.SX], ca.SX]
    swing_foot_centre: Callable[[ca.SX], ca.SX]
    foot_radius: float
    toe_off_impulse: Callable[[ca.SX, ca.SX, list[PlanarPose]], ca.SX]
    heel_strike_guard: Callable[[ca.SX], tuple[ca.SX, ca.SX]]
    drawing_points: Callable[[ca.SX], list[ca.SX]]
    point_names: tuple[str, ...]
    drawing_lines: tuple[tuple[str, ...], ...]
    gravity: tuple[float, float]
    limit_rows: np.ndarray
    limit_names: tuple[str, ...]


class PlanarWalker:
    """A planar walker as named CasADi Functions (state x = (u, udot), controls p).

    Functions (inputs -> outputs):
      * ``ode``            (x, p) -> xdot            continuous dynamics, limits ignored
      * ``dynamics``       (x, p) -> (M, F)          Mbar(u) uddot = F(u, udot, p)
      * ``ode_limited``    (x, p, active) -> (xdot, tau_v)  knee limits held, (4.8)
      * ``ode_forced``     (x, p, tau_v) -> xdot     given limit torques A^T tau_v added
      * ``dynamics_residual`` (x, uddot, p, tau_v) -> Mbar uddot - F - A^T tau_v  (implicit form)
      * ``limit_values``   (x) -> g                  a_j^T u - b_j, >= 0 is allowed
      * ``limit_stop``     (x, active) -> x_plus     velocity into flagged limits removed (4.6)
      * ``heel_strike``    (x) -> (value, armed)     contact when value crosses 0 downward
                                                     while armed > 0
      * ``impact``         (x, p) -> x_plus          toe-off + heel strike + relabelling
      * ``origin_shift``   (x) -> dx                 forward move of the origin at impact
      * ``torques``        (x, p) -> tau             joint torques in ``torque_names`` order
      * ``energy``         (x, p) -> (kinetic, gravity, elastic)   J per unit mass
      * ``parts_state``    (x) -> (z, zdot)          part poses and velocities, slope frame
      * ``points``         (x) -> P (2, K)           drawing points, slope frame
    """

    def __init__(self, description: WalkerDescription):
        d = description
        self.description = d
        self.name = d.name
        n = len(d.coordinate_names)
        self.n_q = n
        self.coordinate_names = d.coordinate_names
        self.state_names = d.coordinate_names + tuple("d" + c for c in d.coordinate_names)
        self.control_names = d.control_names
        self.point_names = d.point_names
        self.drawing_lines = d.drawing_lines
        self.limit_names = d.limit_names
        self.n_limits = len(d.limit_names)
        self.limit_rows = np.asarray(d.limit_rows, dtype=float).reshape(self.n_limits, n)
        self.limit_relabel = self._limit_relabel()
        self.parts = d.parts
        self.gravity = d.gravity
        self.foot_radius = d.foot_radius

        u = ca.SX.sym("u", n)
        ud = ca.SX.sym("udot", n)
        p = ca.SX.sym("p", len(d.control_names))
        x = ca.vertcat(u, ud)
        self._x, self._p = x, p

        poses = d.poses(u)
        z = planar.stack_poses(poses)
        zdot = ca.jtimes(z, u, ud)
        mass = planar.mass_matrix(d.parts)
        joints = d.joint_torques(u, ud, p)
        self.torque_names = tuple(j.name for j in joints)
        force = planar.gravity_force(d.parts, d.gravity) + self._joint_force(joints, len(d.parts))
        eom = tmt.equations_of_motion(z, u, ud, mass, force)
        uddot = ca.solve(eom.mass_matrix, eom.force)

        self.ode = ca.Function("ode", [x, p], [ca.vertcat(ud, uddot)], ["x", "p"], ["xdot"])
        self.dynamics = ca.Function(
            "dynamics", [x, p], [eom.mass_matrix, eom.force], ["x", "p"], ["M", "F"]
        )
        self.torques = ca.Function(
            "torques", [x, p], [ca.vertcat(*[j.torque for j in joints])], ["x", "p"], ["tau"]
        )
        self.parts_state = ca.Function("parts_state", [x], [z, zdot], ["x"], ["z", "zdot"])
        self.points = ca.Function(
            "points", [x], [ca.horzcat(*d.drawing_points(u))], ["x"], ["points"]
        )
        self.energy = ca.Function(
            "energy",
            [x, p],
            [
                planar.kinetic_energy(d.parts, zdot),
                planar.potential_energy(d.parts, z, d.gravity),
                d.elastic_energy(u, p),
            ],
            ["x", "p"],
            ["kinetic", "gravity", "elastic"],
        )
        value, armed = d.heel_strike_guard(u)
        self.heel_strike = ca.Function("heel_strike", [x], [value, armed], ["x"], ["value", "armed"])
        self._build_impact(u, ud, p, poses, z, mass)
        self._build_limits(x, u, ud, p, eom)

    def _limit_relabel(self) -> tuple[int, ...]:
        """Which limit each limit becomes at heel strike: limit j of the new labelling is
        limit ``limit_relabel[j]`` of the old one (stance knee <-> swing knee)."""
        permutation = np.eye(self.n_q)[list(self.description.coordinate_relabel)]
        relabel = []
        for row in self.limit_rows:
            matches = [k for k, old in enumerate(self.limit_rows) if np.allclose(row @ permutation, old)]
            if len(matches) != 1:
                raise ValueError("joint limits must map onto each other under the leg relabelling")
            relabel.append(matches[0])
        return tuple(relabel)

    @staticmethod
    def _joint_force(joints: Sequence[JointTorque], n_parts: int) -> ca.SX:
        """z-space generalized force of the joint torques (torques act on part angles)."""
        f = ca.SX.zeros(3 * n_parts, 1)
        for j in joints:
            f[3 * j.on + 2] += j.torque
            if j.against is not None:
                f[3 * j.against + 2] -= j.torque
        return f

    def _build_impact(self, u, ud, p, poses, z, mass) -> None:
        d = self.description
        relabel = list(d.coordinate_relabel)
        u_new = ca.SX.sym("u_new", self.n_q)
        poses_new = d.poses(u_new)
        z_after = planar.stack_poses([poses_new[k] for k in d.part_relabel])
        T_after = ca.substitute(ca.jacobian(z_after, u_new), u_new, u[relabel])
        T_before = ca.jacobian(z, u)
        impulse = d.toe_off_impulse(u, p, poses)
        ud_new = tmt.impact_velocities(T_before, T_after, mass, ud, impulse)
        x_plus = ca.vertcat(u[relabel], ud_new)
        self.impact = ca.Function("impact", [ca.vertcat(u, ud), p], [x_plus], ["x", "p"], ["x_plus"])
        shift = d.swing_foot_centre(u)[0] - ca.substitute(d.stance_foot_centre(u_new)[0], u_new, u[relabel])
        self.origin_shift = ca.Function("origin_shift", [ca.vertcat(u, ud)], [shift], ["x"], ["dx"])

    def _build_limits(self, x, u, ud, p, eom) -> None:
        n_l = self.n_limits
        active = ca.SX.sym("active", n_l)
        A = ca.DM(self.limit_rows)
        self.limit_values = ca.Function("limit_values", [x], [A @ u], ["x"], ["g"])
        limit_torques = ca.SX.sym("tau_v", n_l)
        forced = ca.solve(eom.mass_matrix, eom.force + A.T @ limit_torques)
        self.ode_forced = ca.Function(
            "ode_forced", [x, p, limit_torques], [ca.vertcat(ud, forced)],
            ["x", "p", "tau_v"], ["xdot"],
        )
        acceleration = ca.SX.sym("uddot", self.n_q)
        self.dynamics_residual = ca.Function(
            "dynamics_residual", [x, acceleration, p, limit_torques],
            [eom.mass_matrix @ acceleration - eom.force - A.T @ limit_torques],
            ["x", "uddot", "p", "tau_v"], ["residual"],
        )
        uddot, tau_v = tmt.limit_constrained_accelerations(eom.mass_matrix, eom.force, A, active)
        self.ode_limited = ca.Function(
            "ode_limited", [x, p, active], [ca.vertcat(ud, uddot), tau_v],
            ["x", "p", "active"], ["xdot", "tau_v"],
        )
        ud_plus = tmt.remove_velocity_into_limits(eom.mass_matrix, A, active, ud)
        self.limit_stop = ca.Function(
            "limit_stop", [x, active], [ca.vertcat(u, ud_plus)], ["x", "active"], ["x_plus"]
        )

    def control_vector(self, values: dict[str, float]) -> np.ndarray:
        """Controls as a vector in ``control_names`` order; unknown or missing names raise."""
        unknown = set(values) - set(self.control_names)
        if unknown:
            raise ValueError(f"unknown control(s) {sorted(unknown)} for {self.name}; known: {self.control_names}")
        missing = [c for c in self.control_names if c not in values]
        if missing:
            raise ValueError(f"missing control(s) {missing} for {self.name}")
        return np.array([float(values[c]) for c in self.control_names])
