"""What contact estimation works on: per-frame contact data, and the environment (a ground
plane and the contact law's parameters) with its parametrisation theta.

theta = (tilt a, tilt b, offset, kN, dN, dT): the plane normal is the recording's nominal
up tilted by a about one horizontal axis and b about the other (``plane_normal``), so it
is always a unit vector; the offset is n . p on the plane (m); kN (1/s^2), dN, dT (1/s)
as in ``dynamics.contact``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class ContactData:
    """What the estimation needs per frame, from a fitted motion and its body.

    ``root0`` (T, 6): root force (N) and torque (N m, world frame) with no contact;
    ``maps`` (T, 6, 3 Nc): derivative of the root wrench by the stacked contact forces
    (point-major: x, y, z of point 0, then point 1, ...); ``points``/``velocities``
    (T, Nc, 3): contact points in the world (m, m/s); ``mass`` kg; ``up`` the nominal up;
    ``point_index`` (Nc,): which of the body's contact points these are.
    """

    t: np.ndarray
    root0: np.ndarray
    maps: np.ndarray
    points: np.ndarray
    velocities: np.ndarray
    mass: float
    up: np.ndarray
    point_index: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.t)

    def frames(self, keep: np.ndarray) -> ContactData:
        """The same data at the frames where ``keep`` (bool, per frame) is true."""
        keep = np.asarray(keep, bool)
        return dataclasses.replace(self, t=self.t[keep], root0=self.root0[keep], maps=self.maps[keep],
                                   points=self.points[keep], velocities=self.velocities[keep])

    @property
    def n_points(self) -> int:
        return self.points.shape[1]


@dataclass(frozen=True)
class Environment:
    """A ground plane n . p = offset (unit n, m) and the contact law parameters."""

    normal: np.ndarray
    offset: float
    kN: float
    dN: float
    dT: float


def horizontal_axes(up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to ``up`` and to each other (a right-handed triad)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    helper = np.array([1.0, 0.0, 0.0]) if abs(up[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = helper - up * (helper @ up)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1)


def plane_normal(a, b, up: np.ndarray):
    """``up`` rotated by a about the first horizontal axis, then by b about the second
    (radians); unit length by construction. Works on numpy and casadi values."""
    e1, e2 = horizontal_axes(up)
    up = np.asarray(up, float) / np.linalg.norm(up)
    cos, sin = (ca.cos, ca.sin) if isinstance(a, (ca.SX, ca.MX)) else (np.cos, np.sin)
    # rotate up about e1 by a: up -> cos a up - sin a e2; then about e2 by b
    n1_up, n1_e2 = cos(a), -sin(a)
    return (cos(b) * n1_up) * up + (sin(b) * n1_up) * e1 + n1_e2 * e2


def tilt_angles(normal: np.ndarray, up: np.ndarray) -> tuple[float, float]:
    """Inverse of ``plane_normal`` for a unit ``normal`` on the upper hemisphere."""
    e1, e2 = horizontal_axes(up)
    up = np.asarray(up, float) / np.linalg.norm(up)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = float(np.arcsin(np.clip(-n @ e2, -1, 1)))
    b = float(np.arctan2(n @ e1, n @ up))
    return a, b


def environment_from_theta(theta: np.ndarray, up: np.ndarray) -> Environment:
    """The environment of a parameter vector theta (module docstring)."""
    a, b, offset, kN, dN, dT = (float(x) for x in theta)
    return Environment(plane_normal(a, b, up), offset, kN, dN, dT)


def theta_from_environment(env: Environment, up: np.ndarray) -> np.ndarray:
    """The parameter vector theta of an environment whose normal is within 90 deg of ``up``."""
    return np.array([*tilt_angles(env.normal, up), env.offset, env.kN, env.dN, env.dT])
