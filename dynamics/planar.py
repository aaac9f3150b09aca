"""Planar rigid parts in z-space: pose (x, y, theta) per part, as used by the walkers.

A planar multibody model lists its parts (mass, moment of inertia about the centre of
mass) and gives, for each, the centre-of-mass position and orientation as CasADi
expressions of the generalized coordinates. This module stacks them into the z-space
quantities the TMT method needs (mass matrix, gravity, point forces) and into energies
and momenta used by the physics checks. Frame: the walker's slope frame, x along the
slope (forward), y along the slope normal (up); angles counter-clockwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca

Symbolic = ca.SX | ca.MX


@dataclass(frozen=True)
class PlanarPart:
    """One rigid part: mass (kg) and moment of inertia about its centre of mass (kg m^2)."""

    name: str
    mass: float
    inertia: float


@dataclass(frozen=True)
class PlanarPose:
    """Centre of mass (x, y) in m and orientation theta in rad of one part."""

    x: Symbolic
    y: Symbolic
    theta: Symbolic


def stack_poses(poses: Sequence[PlanarPose]) -> Symbolic:
    """z = (x_1, y_1, theta_1, ..., x_n, y_n, theta_n)."""
    return ca.vertcat(*[ca.vertcat(p.x, p.y, p.theta) for p in poses])


def mass_matrix(parts: Sequence[PlanarPart]) -> ca.DM:
    """z-space mass matrix diag(m_1, m_1, I_1, ...)."""
    return ca.diag(ca.vertcat(*[ca.vertcat(p.mass, p.mass, p.inertia) for p in parts]))


def gravity_force(parts: Sequence[PlanarPart], gravity: Sequence[float]) -> ca.DM:
    """z-space gravity force (m g_x, m g_y, 0) per part; ``gravity`` in m/s^2."""
    return ca.vertcat(*[ca.vertcat(p.mass * gravity[0], p.mass * gravity[1], 0) for p in parts])


def point_force(
    n_parts: int, index: int, pose: PlanarPose, point: Symbolic, force: Symbolic
) -> Symbolic:
    """z-space force of a force ``force`` (2,) applied at ``point`` (2,) on part ``index``.

    The part receives the force at its centre of mass and the torque (point - c) x force.
    """
    lever = point - ca.vertcat(pose.x, pose.y)
    torque = lever[0] * force[1] - lever[1] * force[0]
    blocks = [ca.DM.zeros(3, 1) for _ in range(n_parts)]
    blocks[index] = ca.vertcat(force[0], force[1], torque)
    return ca.vertcat(*blocks)


def kinetic_energy(parts: Sequence[PlanarPart], zdot: Symbolic) -> Symbolic:
    """Sum of 1/2 m |v|^2 + 1/2 I omega^2 over the parts (J)."""
    return 0.5 * ca.dot(zdot, mass_matrix(parts) @ zdot)


def potential_energy(parts: Sequence[PlanarPart], z: Symbolic, gravity: Sequence[float]) -> Symbolic:
    """Gravitational potential energy -sum m g.c (J), zero at the slope-frame origin."""
    return -ca.dot(gravity_force(parts, gravity), z)


def angular_momentum(parts: Sequence[PlanarPart], z: Symbolic, zdot: Symbolic, point: Symbolic) -> Symbolic:
    """Total angular momentum about a fixed ``point`` (2,): sum m (c - p) x v + I omega."""
    total = 0
    for i, part in enumerate(parts):
        rx, ry = z[3 * i] - point[0], z[3 * i + 1] - point[1]
        vx, vy, omega = zdot[3 * i], zdot[3 * i + 1], zdot[3 * i + 2]
        total = total + part.mass * (rx * vy - ry * vx) + part.inertia * omega
    return total
