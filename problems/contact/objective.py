"""The contact-estimation objective (5.10) as one vectorised casadi graph.

For theta = (tilt a, tilt b, offset, kN, dN, dT) the objective is the mean squared root
wrench over the T frames (N^2; torques divided by ``TORQUE_LENGTH``)::

    J(theta) = |r(theta)|^2 / T,   r = w0 + B F(theta)

with ``w0`` (6T) the weighted root wrenches with no contact, ``B`` (6T x 3NT, block
diagonal by frame) their derivative by the stacked contact forces, and ``F`` the forces of
all (frame, point) pairs. The contact law is applied once to 3 x (N T) matrices of
positions and velocities, so every node of the graph is a vector operation over all pairs:
evaluation and automatic differentiation (gradient and the exact 6 x 6 Hessian) cost a
few vector passes instead of thousands of scalar calls of a mapped per-point function
(about 3x faster for the value and gradient, 3x for the Hessian, than ``Function.map``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from dynamics.contact import ContactLaw
from problems.contact.data import ContactData, plane_normal

TORQUE_LENGTH = 1.0  # m: root torques are compared with forces as torque / TORQUE_LENGTH
THETA_NAMES = ("tilt_a", "tilt_b", "offset", "kN", "dN", "dT")


def wrench_scale() -> np.ndarray:
    """Per-component weights of a root wrench (force N, torque N m) in the objective."""
    return np.array([1.0, 1.0, 1.0, 1 / TORQUE_LENGTH, 1 / TORQUE_LENGTH, 1 / TORQUE_LENGTH])


def _columns(a: np.ndarray) -> ca.DM:
    """(T, N, 3) per-frame point arrays -> 3 x (N T) columns, frame-major."""
    return ca.DM(np.transpose(a, (2, 1, 0)).reshape(3, -1, order="F"))


def contact_forces_symbolic(data: ContactData, theta: ca.MX, law: ContactLaw = ContactLaw()) -> ca.MX:
    """The contact forces (N) of ``theta`` (casadi 6-vector) at every frame and point, as a
    casadi 3 x (N T) matrix (column k N + i: point i of frame k)."""
    normal = plane_normal(theta[0], theta[1], data.up)
    return law.expression(_columns(data.points), _columns(data.velocities), normal,
                          theta[2], theta[3], theta[4], theta[5]) * data.mass


def objective_value(data: ContactData, law: ContactLaw = ContactLaw()) -> ca.Function:
    """theta -> J (N^2), the mean squared root wrench.

    B is block diagonal (6 x 3N per frame), so B F is computed as six dense row sums:
    component i of every frame's wrench is sum1(B_i * F) with B_i (3N x T) holding row i
    of each block and F the forces reshaped to one column (3N) per frame. Cheaper to build
    and to differentiate than a product with the sparse 6T x 3NT matrix."""
    scale = wrench_scale()
    rows = [ca.DM(data.maps[:, i, :].T * scale[i]) for i in range(6)]
    w0 = ca.DM((data.root0 * scale).T)
    theta = ca.MX.sym("theta", len(THETA_NAMES))
    forces = ca.reshape(contact_forces_symbolic(data, theta, law), 3 * data.n_points, data.n_frames)
    residual = w0 + ca.vertcat(*[ca.sum1(row * forces) for row in rows])
    return ca.Function("root_objective", [theta], [ca.sumsqr(residual) / data.n_frames], ["theta"], ["objective"])


def impulse_gap(data: ContactData, law: ContactLaw = ContactLaw()) -> ca.Function:
    """theta -> (mean law force along ``up`` - mean needed force along ``up``) / (m g),
    over the T frames (dimensionless).

    The needed force is the root force without contact (``root0``), the whole-body
    Newton-Euler balance m (a_com - g). Over consecutive frames with forward differences
    its mean telescopes to m g + m (v_end - v_start) / duration, the impulse-momentum
    balance of the clip, whatever the contact law; a zero gap makes the law's forces
    respect it too (``problems.contact.fit.estimate(..., impulse=True)``)."""
    from dynamics.gravity import STANDARD_GRAVITY

    up = np.asarray(data.up, float) / np.linalg.norm(data.up)
    theta = ca.MX.sym("theta", len(THETA_NAMES))
    forces = contact_forces_symbolic(data, theta, law)
    law_mean = ca.sum2(ca.mtimes(ca.DM(up).T, forces)) / data.n_frames
    needed_mean = float(np.mean(data.root0[:, :3] @ up))
    weight = data.mass * STANDARD_GRAVITY
    return ca.Function("impulse_gap", [theta], [(law_mean - needed_mean) / weight], ["theta"], ["gap"])
