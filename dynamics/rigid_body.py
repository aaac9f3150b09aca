"""Mass properties of rigid bodies (thesis section 2.1.1, Table 2.1).

Units are SI: kg, m, kg m^2. A shape is described in its own axis-aligned frame with the
centre of mass at the origin; :meth:`MassProperties.transformed` places it in another
frame (``x = R x' + c``). Inertia tensors follow (2.4):
``I_ij = int rho (||r||^2 delta_ij - r_i r_j) dV`` with ``r`` measured from the centre of
mass unless stated otherwise.

Table 2.1 as printed garbles the elliptical cylinder; the correct principal moments for
length ``l`` along x and semi-axes ``ry``, ``rz`` are
``Ix = m (ry^2 + rz^2) / 4``, ``Iy = m (3 rz^2 + l^2) / 12``, ``Iz = m (3 ry^2 + l^2) / 12``
(the cylinder is the case ``ry = rz = r``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np


def _frozen_array(value: object, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.array(value, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite array of shape {shape}, got {arr!r}")
    arr.flags.writeable = False
    return arr


def _positive(**values: float) -> None:
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be positive and finite, got {value!r}")


def parallel_axes(inertia: np.ndarray, mass: float, com: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Inertia tensor (kg m^2) about ``point`` from the one about the centre of mass (2.7).

    ``I + m (||d||^2 E - d d^T)`` with ``d = point - com``; all quantities in one frame.
    """
    d = np.asarray(point, dtype=float) - np.asarray(com, dtype=float)
    return np.asarray(inertia, dtype=float) + mass * ((d @ d) * np.eye(3) - np.outer(d, d))


def world_inertia(rotation: np.ndarray, inertia_body: np.ndarray) -> np.ndarray:
    """Inertia tensor in the world frame, ``R I' R^T`` (2.6), about the same point.

    ``rotation`` maps body to world coordinates (e.g. ``quaternion.rotation_matrix(q)``).
    """
    r = np.asarray(rotation, dtype=float)
    return r @ np.asarray(inertia_body, dtype=float) @ r.T


@dataclass(frozen=True)
class MassProperties:
    """Mass (kg), centre of mass ``com`` (m, shape (3,)) and inertia tensor about the
    centre of mass (kg m^2, symmetric 3x3), all in one frame. Arrays are read-only."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        _positive(mass=self.mass)
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", _frozen_array(self.com, (3,), "com"))
        inertia = _frozen_array(self.inertia, (3, 3), "inertia")
        if not np.allclose(inertia, inertia.T, rtol=1e-12, atol=1e-14 * np.abs(inertia).max()):
            raise ValueError(f"inertia must be symmetric, got {inertia!r}")
        object.__setattr__(self, "inertia", inertia)

    def inertia_about(self, point: np.ndarray) -> np.ndarray:
        """Inertia tensor (kg m^2) about ``point`` (m), by :func:`parallel_axes`."""
        return parallel_axes(self.inertia, self.mass, self.com, point)

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> MassProperties:
        """The same body after the rigid motion ``x -> R x + c``: centre of mass ``R com + c``,
        inertia ``R I R^T`` (:func:`world_inertia`)."""
        r = np.asarray(rotation, dtype=float)
        com = r @ self.com + np.asarray(translation, dtype=float)
        return MassProperties(self.mass, com, world_inertia(r, self.inertia))


def combine(parts: Sequence[MassProperties]) -> MassProperties:
    """Mass properties of rigidly joined parts (given in one frame): total mass, mass-weighted
    centre of mass, and the sum of the parts' inertias moved to that centre (2.7)."""
    if not parts:
        raise ValueError("combine needs at least one part")
    mass = sum(p.mass for p in parts)
    com = sum(p.mass * p.com for p in parts) / mass
    inertia = sum(p.inertia_about(com) for p in parts)
    return MassProperties(mass, com, inertia)


def _principal(mass: float, ix: float, iy: float, iz: float) -> MassProperties:
    return MassProperties(mass, np.zeros(3), np.diag([ix, iy, iz]))


@dataclass(frozen=True)
class Prism:
    """Rectangular prism (box): depth ``a`` along x, height ``b`` along y, width ``c`` along z (m)."""

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        _positive(a=self.a, b=self.b, c=self.c)

    @property
    def volume(self) -> float:
        """m^3."""
        return self.a * self.b * self.c

    def mass_properties(self, mass: float) -> MassProperties:
        """Uniform body of ``mass`` kg, centred at the origin, axes as in Table 2.1."""
        a2, b2, c2 = self.a**2, self.b**2, self.c**2
        return _principal(mass, mass * (b2 + c2) / 12, mass * (a2 + c2) / 12, mass * (a2 + b2) / 12)


@dataclass(frozen=True)
class Cylinder:
    """Solid circular cylinder: ``length`` along x, ``radius`` in the y-z plane (m)."""

    length: float
    radius: float

    def __post_init__(self) -> None:
        _positive(length=self.length, radius=self.radius)

    @property
    def volume(self) -> float:
        """m^3."""
        return math.pi * self.radius**2 * self.length

    def mass_properties(self, mass: float) -> MassProperties:
        """Uniform body of ``mass`` kg, centred at the origin, axes as in Table 2.1."""
        r2, l2 = self.radius**2, self.length**2
        transverse = mass * (3 * r2 + l2) / 12
        return _principal(mass, mass * r2 / 2, transverse, transverse)


@dataclass(frozen=True)
class EllipticalCylinder:
    """Solid cylinder of elliptical section: ``length`` along x, semi-axes ``ry`` along y
    and ``rz`` along z (m)."""

    length: float
    ry: float
    rz: float

    def __post_init__(self) -> None:
        _positive(length=self.length, ry=self.ry, rz=self.rz)

    @property
    def volume(self) -> float:
        """m^3."""
        return math.pi * self.ry * self.rz * self.length

    def mass_properties(self, mass: float) -> MassProperties:
        """Uniform body of ``mass`` kg, centred at the origin (corrected Table 2.1 entries)."""
        ry2, rz2, l2 = self.ry**2, self.rz**2, self.length**2
        return _principal(
            mass, mass * (ry2 + rz2) / 4, mass * (3 * rz2 + l2) / 12, mass * (3 * ry2 + l2) / 12
        )


@dataclass(frozen=True)
class Sphere:
    """Solid ball of ``radius`` (m)."""

    radius: float

    def __post_init__(self) -> None:
        _positive(radius=self.radius)

    @property
    def volume(self) -> float:
        """m^3."""
        return 4 / 3 * math.pi * self.radius**3

    def mass_properties(self, mass: float) -> MassProperties:
        """Uniform body of ``mass`` kg, centred at the origin."""
        moment = 2 / 5 * mass * self.radius**2
        return _principal(mass, moment, moment, moment)


@dataclass(frozen=True)
class Ellipsoid:
    """Solid ellipsoid with semi-axes ``rx``, ``ry``, ``rz`` along x, y, z (m)."""

    rx: float
    ry: float
    rz: float

    def __post_init__(self) -> None:
        _positive(rx=self.rx, ry=self.ry, rz=self.rz)

    @property
    def volume(self) -> float:
        """m^3."""
        return 4 / 3 * math.pi * self.rx * self.ry * self.rz

    def mass_properties(self, mass: float) -> MassProperties:
        """Uniform body of ``mass`` kg, centred at the origin, axes as in Table 2.1."""
        x2, y2, z2 = self.rx**2, self.ry**2, self.rz**2
        return _principal(mass, mass * (y2 + z2) / 5, mass * (x2 + z2) / 5, mass * (x2 + y2) / 5)
