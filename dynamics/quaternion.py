"""Quaternion algebra and rotation maps (thesis section 2.3) for CasADi and numpy.

Conventions
-----------
* A quaternion is stored as ``(w, x, y, z)``: scalar part first, then the vector part.
* A unit quaternion ``q`` maps the body frame to the world frame: a point with body
  coordinates ``x'`` has world coordinates ``x = R(q) x'`` (relative to the body origin).
* Angular velocities are in rad/s, ``omega_body`` (thesis omega') in body coordinates,
  ``omega`` in world coordinates; quaternion rates ``qdot`` are in 1/s.

Backends
--------
Every function accepts casadi ``SX``, ``MX`` or ``DM`` (4-vectors; results are column
vectors or matrices of the same casadi type) or anything numpy can convert (results are
``numpy.ndarray``). numpy inputs may be stacked along leading axes: a ``(..., 4)`` array
is treated as a batch of quaternions and gives ``(..., 4)``, ``(..., 3)`` or
``(..., n, m)`` outputs. Each formula is written once in terms of scalar components;
:class:`_Backend` supplies the few operations that differ (component access,
assembling vectors and matrices, matrix-vector products, elementary functions).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence, Union

import casadi as ca
import numpy as np

ArrayLike = Union[np.ndarray, ca.SX, ca.MX, ca.DM, Sequence[float]]
"""A quaternion (4 entries), a 3-vector or a matrix, casadi or numpy."""

Scalar = Union[float, np.ndarray, ca.SX, ca.MX, ca.DM]
"""A scalar (numpy: possibly a batch of scalars with the leading shape of the inputs)."""

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def _np_vector(*entries: Scalar) -> np.ndarray:
    return np.stack(np.broadcast_arrays(*entries), axis=-1)


def _np_matrix(rows: Sequence[Sequence[Scalar]]) -> np.ndarray:
    flat = np.broadcast_arrays(*(entry for row in rows for entry in row))
    return np.stack(flat, axis=-1).reshape(flat[0].shape + (len(rows), len(rows[0])))


def _np_component(a: ArrayLike, size: int, index: int) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"expected an array with last axis of length {size}, got shape {arr.shape}")
    return arr[..., index]


def _ca_component(a: ArrayLike, size: int, index: int) -> ca.SX | ca.MX | ca.DM:
    if not isinstance(a, _CASADI_TYPES):
        a = ca.DM(np.asarray(a, dtype=float).reshape(-1))
    if a.numel() != size or min(a.shape) != 1:
        raise ValueError(f"expected a casadi vector with {size} entries, got shape {a.shape}")
    return a[index]


def _ca_matrix(rows: Sequence[Sequence[Scalar]]) -> ca.SX | ca.MX | ca.DM:
    return ca.vertcat(*(ca.horzcat(*row) for row in rows))


@dataclass(frozen=True)
class _Backend:
    """The operations that differ between casadi and numpy."""

    component: Callable[[ArrayLike, int, int], Scalar]  # (array, expected size, index)
    vector: Callable[..., ArrayLike]  # entries -> vector
    matrix: Callable[[Sequence[Sequence[Scalar]]], ArrayLike]  # rows of entries -> matrix
    matvec: Callable[[ArrayLike, ArrayLike], ArrayLike]
    sqrt: Callable[[Scalar], Scalar]
    sin: Callable[[Scalar], Scalar]
    cos: Callable[[Scalar], Scalar]

    def parts(self, a: ArrayLike, size: int) -> tuple:
        """The ``size`` components of ``a`` (checked to have exactly ``size`` entries)."""
        return tuple(self.component(a, size, i) for i in range(size))


_NUMPY = _Backend(
    component=_np_component,
    vector=_np_vector,
    matrix=_np_matrix,
    matvec=lambda m, v: np.einsum("...ij,...j->...i", m, v),
    sqrt=np.sqrt,
    sin=np.sin,
    cos=np.cos,
)

_CASADI = _Backend(
    component=_ca_component,
    vector=ca.vertcat,
    matrix=_ca_matrix,
    matvec=ca.mtimes,
    sqrt=ca.sqrt,
    sin=ca.sin,
    cos=ca.cos,
)


def _backend(*args: object) -> _Backend:
    """casadi if any argument is a casadi type, numpy otherwise."""
    return _CASADI if any(isinstance(a, _CASADI_TYPES) for a in args) else _NUMPY


def _dot(a: Sequence[Scalar], b: Sequence[Scalar]) -> Scalar:
    return sum(ai * bi for ai, bi in zip(a, b))


def _cross(a: Sequence[Scalar], b: Sequence[Scalar]) -> tuple:
    return (
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    )


def product(q0: ArrayLike, q1: ArrayLike) -> ArrayLike:
    """Quaternion product ``q0 o q1`` (2.44).

    ``(w0 w1 - u0.u1, w0 u1 + w1 u0 + u0 x u1)``. For unit quaternions, ``q1 o q0`` is the
    rotation ``q0`` followed by ``q1``.
    """
    be = _backend(q0, q1)
    w0, *u0 = be.parts(q0, 4)
    w1, *u1 = be.parts(q1, 4)
    cross = _cross(u0, u1)
    vec = (w0 * b + w1 * a + c for a, b, c in zip(u0, u1, cross))
    return be.vector(w0 * w1 - _dot(u0, u1), *vec)


def conjugate(q: ArrayLike) -> ArrayLike:
    """Conjugate ``q* = (w, -u)``; for a unit quaternion it is the inverse rotation."""
    be = _backend(q)
    w, x, y, z = be.parts(q, 4)
    return be.vector(w, -x, -y, -z)


def squared_norm(q: ArrayLike) -> Scalar:
    """``||q||^2 = w^2 + x^2 + y^2 + z^2`` (dimensionless)."""
    be = _backend(q)
    parts = be.parts(q, 4)
    return _dot(parts, parts)


def inverse(q: ArrayLike) -> ArrayLike:
    """Multiplicative inverse ``q^-1 = q* / ||q||^2`` (2.45), so ``q^-1 o q = 1``."""
    be = _backend(q)
    n2 = squared_norm(q)
    w, x, y, z = be.parts(q, 4)
    return be.vector(w / n2, -x / n2, -y / n2, -z / n2)


def normalize(q: ArrayLike) -> ArrayLike:
    """``q / ||q||``: the unit quaternion of the same rotation (projection onto (2.55))."""
    be = _backend(q)
    n = be.sqrt(squared_norm(q))
    return be.vector(*(c / n for c in be.parts(q, 4)))


def Q(q: ArrayLike) -> ArrayLike:
    """Left quaternion matrix (2.49): ``q o p = Q(q) p`` for every quaternion ``p``.

    ``[[w, -u^T], [u, w E + X(u)]]`` with ``X`` the cross-product matrix :func:`skew`.
    """
    be = _backend(q)
    w, x, y, z = be.parts(q, 4)
    return be.matrix(
        [
            [w, -x, -y, -z],
            [x, w, -z, y],
            [y, z, w, -x],
            [z, -y, x, w],
        ]
    )


def Qbar(q: ArrayLike) -> ArrayLike:
    """Right quaternion matrix (2.50): ``p o q = Qbar(q) p`` for every quaternion ``p``.

    ``[[w, -u^T], [u, w E - X(u)]]``.
    """
    be = _backend(q)
    w, x, y, z = be.parts(q, 4)
    return be.matrix(
        [
            [w, -x, -y, -z],
            [x, w, z, -y],
            [y, -z, w, x],
            [z, y, -x, w],
        ]
    )


def skew(v: ArrayLike) -> ArrayLike:
    """Cross-product matrix ``X(v)`` (2.51): ``X(v) a = v x a``."""
    be = _backend(v)
    x, y, z = be.parts(v, 3)
    return be.matrix(
        [
            [0.0, -z, y],
            [z, 0.0, -x],
            [-y, x, 0.0],
        ]
    )


def rotation_matrix(q: ArrayLike) -> ArrayLike:
    """Rotation matrix ``R(q)`` (2.54), body-to-world: ``x = R(q) x'``.

    The entries are homogeneous quadratics in ``q``, so for a non-unit ``q`` the matrix is
    ``||q||^2`` times the rotation of ``q / ||q||`` (rotation followed by scaling).
    The printed (2.54) has a sign typo in entry (1, 3), which must read ``2(xz + wy)``;
    the form below equals the lower-right block of ``Q(q) Qbar(q)^T`` (2.53).
    """
    be = _backend(q)
    w, x, y, z = be.parts(q, 4)
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    return be.matrix(
        [
            [ww + xx - yy - zz, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), ww - xx + yy - zz, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), ww - xx - yy + zz],
        ]
    )


def rotate(q: ArrayLike, x: ArrayLike) -> ArrayLike:
    """Rotate a body-frame 3-vector into the world frame: ``x = R(q) x'`` (2.52)."""
    be = _backend(q, x)
    return be.matvec(rotation_matrix(q), be.vector(*be.parts(x, 3)))


def from_axis_angle(axis: ArrayLike, angle: Scalar) -> ArrayLike:
    """Unit quaternion ``(cos(angle/2), sin(angle/2) v)`` of a rotation by ``angle`` (rad)
    about the direction ``v = axis / ||axis||`` (right-handed); ``axis`` must be non-zero."""
    be = _backend(axis, angle)
    a = be.parts(axis, 3)
    n = be.sqrt(_dot(a, a))
    s = be.sin(angle / 2) / n
    return be.vector(be.cos(angle / 2), *(c * s for c in a))


def _pure(be: _Backend, v: ArrayLike) -> ArrayLike:
    """The pure quaternion ``(0, v)`` of a 3-vector."""
    x, y, z = be.parts(v, 3)
    return be.vector(0.0, x, y, z)


def _vector_part(be: _Backend, q: ArrayLike) -> ArrayLike:
    _, x, y, z = be.parts(q, 4)
    return be.vector(x, y, z)


def project_velocity(q: ArrayLike, qdot: ArrayLike) -> ArrayLike:
    """Project a quaternion rate onto the tangent space of the unit sphere at ``q`` (2.56).

    ``qdot - (qdot.q / ||q||^2) q``, which is the thesis's ``qdot - (qdot.q) q`` for the
    unit ``q`` it assumes; the result satisfies ``qdot.q = 0``.
    """
    be = _backend(q, qdot)
    qs, qds = be.parts(q, 4), be.parts(qdot, 4)
    c = _dot(qds, qs) / _dot(qs, qs)
    return be.vector(*(qd - c * qc for qd, qc in zip(qds, qs)))


def body_angular_velocity(q: ArrayLike, qdot: ArrayLike) -> ArrayLike:
    """Body-frame angular velocity (rad/s): vector part of ``2 q* o qdot`` (2.58).

    ``q`` must be a unit quaternion; the dropped scalar part is ``2 q.qdot``, zero for a
    tangent ``qdot`` (see :func:`project_velocity`).
    """
    be = _backend(q, qdot)
    return 2 * _vector_part(be, product(conjugate(q), qdot))


def world_angular_velocity(q: ArrayLike, qdot: ArrayLike) -> ArrayLike:
    """World-frame angular velocity (rad/s): vector part of ``2 qdot o q*`` (2.59).

    Equals ``R(q) omega_body`` for a unit ``q``.
    """
    be = _backend(q, qdot)
    return 2 * _vector_part(be, product(qdot, conjugate(q)))


def qdot_from_body_angular_velocity(q: ArrayLike, omega_body: ArrayLike) -> ArrayLike:
    """Quaternion rate (1/s) ``qdot = 1/2 q o (0, omega')`` from the body-frame angular
    velocity (rad/s) (2.14), (2.58); tangent to the unit sphere at ``q``."""
    be = _backend(q, omega_body)
    return 0.5 * product(q, _pure(be, omega_body))


def qdot_from_world_angular_velocity(q: ArrayLike, omega: ArrayLike) -> ArrayLike:
    """Quaternion rate (1/s) ``qdot = 1/2 (0, omega) o q`` from the world-frame angular
    velocity (rad/s) (2.14), (2.59); tangent to the unit sphere at ``q``."""
    be = _backend(q, omega)
    return 0.5 * product(_pure(be, omega), q)


def finite_difference(q_t: ArrayLike, q_next: ArrayLike, dt: Scalar) -> ArrayLike:
    """Unit-norm-aware forward difference of two consecutive quaternions (section 2.3.2).

    The observed ``q_next`` is the normalised result ``alpha q_next`` of an explicit Euler
    step ``q_t + dt qdot_t``; requiring ``qdot_t.q_t = 0`` (2.56) gives
    ``alpha = ||q_t||^2 / (q_next.q_t)`` (``1 / (q_next.q_t)`` for unit ``q_t``) and
    ``qdot_t = (alpha q_next - q_t) / dt`` in 1/s for ``dt`` in s.

    The result does not depend on the sign of ``q_next`` (``alpha`` changes sign with it);
    ``q_next.q_t`` must not be zero (rotations 180 degrees apart within one step).
    """
    be = _backend(q_t, q_next, dt)
    qs, qn = be.parts(q_t, 4), be.parts(q_next, 4)
    alpha = _dot(qs, qs) / _dot(qn, qs)
    return be.vector(*((alpha * b - a) / dt for a, b in zip(qs, qn)))


def hemisphere_continuous(qs: ArrayLike) -> np.ndarray:
    """Flip signs along a ``(T, 4)`` numpy sequence so that consecutive quaternions lie in
    the same half-space (``q_t.q_{t+1} >= 0``), keeping ``q_0``; the rotations are unchanged
    since ``q`` and ``-q`` represent the same rotation."""
    arr = np.asarray(qs, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"expected a (T, 4) sequence, got shape {arr.shape}")
    dots = np.einsum("ij,ij->i", arr[1:], arr[:-1])
    signs = np.cumprod(np.concatenate(([1.0], np.where(dots < 0, -1.0, 1.0))))
    return arr * signs[:, None]


def finite_difference_sequence(qs: ArrayLike, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Quaternion rates along a ``(T, 4)`` numpy sequence sampled every ``dt`` seconds.

    Returns ``(q, qdot)``: ``q`` is :func:`hemisphere_continuous` of the input, shape
    ``(T, 4)``, and ``qdot[t]`` (shape ``(T - 1, 4)``, 1/s) is :func:`finite_difference`
    of ``q[t], q[t + 1]``, tangent at ``q[t]``. The sign flips make consecutive rates
    comparable (e.g. for differencing again into accelerations).
    """
    q = hemisphere_continuous(qs)
    return q, finite_difference(q[:-1], q[1:], dt)
