"""The contact-estimation objective (5.10) and its exact derivatives.

For theta = (tilt a, tilt b, offset, kN, dN, dT) the objective is the mean squared root
wrench over the T frames (N^2; torques divided by ``TORQUE_LENGTH``)::

    J(theta) = |r(theta)|^2 / T,   r = w0 + B F(theta)

with ``w0`` (6T) the scaled root wrenches with no contact, ``B`` (6T x 3N, block diagonal
by frame) their derivative by the stacked contact forces and ``F`` the forces of the N
(frame, point) pairs, each a function of theta and of that point's position and velocity
only. So the exact derivatives assemble from per-point ones::

    grad J = (2/T) Jr^T r,          Jr = B dF/dtheta
    hess J = (2/T) (Jr^T Jr + sum_m (B^T r)_m hess F_m)

The per-point Jacobians (3 x 6) and the lambda-weighted per-point Hessians (6 x 6,
lambda = B^T r) come from small SX functions mapped over the pairs, so the Hessian costs
about five gradients instead of the ~15 that ``casadi.hessian`` of the whole graph takes,
and builds in milliseconds.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dynamics.contact import ContactLaw
from problems.contact_data import ContactData, plane_normal

TORQUE_LENGTH = 1.0  # m: root torques are compared with forces as torque / TORQUE_LENGTH
THETA_NAMES = ("tilt_a", "tilt_b", "offset", "kN", "dN", "dT")


def wrench_scale() -> np.ndarray:
    """Per-component weights of a root wrench (force N, torque N m) in the objective."""
    return np.array([1.0, 1.0, 1.0, 1 / TORQUE_LENGTH, 1 / TORQUE_LENGTH, 1 / TORQUE_LENGTH])


def _columns(a: np.ndarray) -> ca.DM:
    """(T, N, 3) per-frame point arrays -> 3 x (N T) columns, frame-major."""
    return ca.DM(np.transpose(a, (2, 1, 0)).reshape(3, -1, order="F"))


def contact_forces_symbolic(data: ContactData, theta, law: ContactLaw = ContactLaw()):
    """The contact forces (N) of ``theta`` (casadi 6-vector) at every frame and point, as a
    casadi (3 N, T) matrix (column k: point-major x, y, z of frame k)."""
    f = law.function(data.n_points, ca.SX).map(data.n_frames)
    normal = plane_normal(theta[0], theta[1], data.up)
    forces = f(_columns(data.points), _columns(data.velocities), normal, theta[2], theta[3], theta[4], theta[5])
    return ca.reshape(forces, 3 * data.n_points, data.n_frames) * data.mass


def _weighted_maps(data: ContactData) -> tuple[ca.DM, ca.DM]:
    """(w0 (6T), B (6T x 3NT, block diagonal)) with the objective's wrench weights."""
    scale = wrench_scale()
    maps = ca.diagcat(*[ca.DM(data.maps[k] * scale[:, None]) for k in range(data.n_frames)])
    return ca.DM((data.root0 * scale).ravel()), maps


def objective_value(data: ContactData, law: ContactLaw = ContactLaw()) -> ca.Function:
    """theta -> J (N^2), the mean squared root wrench; its reverse-mode gradient (by
    ``Function.factory``) is the cheapest gradient of it."""
    w0, maps = _weighted_maps(data)
    theta = ca.MX.sym("theta", len(THETA_NAMES))
    residual = w0 + maps @ ca.vec(contact_forces_symbolic(data, theta, law))
    return ca.Function("root_objective", [theta], [ca.sumsqr(residual) / data.n_frames], ["theta"], ["objective"])


def objective_hessian(data: ContactData, law: ContactLaw = ContactLaw()) -> ca.Function:
    """theta -> hess J (6 x 6, dense, symmetric), exact, assembled from the per-point
    force Jacobians and lambda-weighted force Hessians (module docstring)."""
    T, pairs = data.n_frames, data.n_frames * data.n_points
    w0, maps = _weighted_maps(data)
    P, V = _columns(data.points), _columns(data.velocities)
    # one contact point: its force (N) and transposed Jacobian (6 x 3) by theta, and the
    # Hessian of lambda . force for a given 3-vector lambda
    p, v, th, lam = ca.SX.sym("p", 3), ca.SX.sym("v", 3), ca.SX.sym("theta", 6), ca.SX.sym("lambda", 3)
    force = law.expression(p, v, plane_normal(th[0], th[1], data.up), th[2], th[3], th[4], th[5]) * data.mass
    point = ca.Function("point_force", [p, v, th], [force, ca.jacobian(force, th).T])
    weighted = ca.Function("point_hessian", [p, v, th, lam], [ca.hessian(ca.dot(lam, force), th)[0]])

    theta = ca.MX.sym("theta", len(THETA_NAMES))
    forces, jacobian_t = point.map(pairs)(P, V, theta)              # 3 x pairs, 6 x 3 pairs
    residual = w0 + maps @ ca.vec(forces)
    jacobian = maps @ jacobian_t.T                                    # 6T x 6
    multipliers = ca.reshape(maps.T @ residual, 3, pairs)
    second_order = weighted.map("point_hessians", "serial", pairs, [2], [0])(P, V, theta, multipliers)
    return ca.Function("root_objective_hessian", [theta], [2 / T * (jacobian.T @ jacobian + second_order)],
                       ["theta"], ["hessian"])
