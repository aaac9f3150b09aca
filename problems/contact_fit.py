"""Estimate the ground plane and the contact law from motion alone (thesis (5.9)-(5.10)).

With a free root the body is fully actuated, so at every frame the inverse dynamics gives
the joint torques and the root wrench (force and torque on the pelvis) that explain the
motion. The contact forces enter that wrench linearly::

    w_root(t; theta) = w0(t) + B(t) f(t; theta)

``w0`` is the root wrench with no contact, ``B = d w_root / d f`` (the same at every theta,
from the body's inverse dynamics) and ``f`` stacks the contact forces of
``dynamics.contact`` at the contact points' positions and velocities. The environment
theta = (plane tilt angles a, b, offset, kN, dN, dT) minimises the mean squared root
wrench (5.10); the root torque (N m) is divided by ``TORQUE_LENGTH`` so both parts are in
newtons. The plane normal is the recording's nominal up tilted by a about one horizontal
axis and b about the other (``plane_normal``), so it is always a unit vector; the offset
is n . p on the plane (m).

Two solvers of the same objective: IPOPT with exact first and second derivatives
(default), and scipy's L-BFGS-B with exact gradients, as the thesis did.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from dynamics.contact import DN_BOUNDS, DT_BOUNDS, KN_BOUNDS, ContactLaw
from ocp.layout import Layout
from ocp.solve import NLP, Solver, SolverOptions

TORQUE_LENGTH = 1.0  # m: root torques are compared with forces as torque / TORQUE_LENGTH
TILT_BOUND = np.radians(30.0)  # the ground is within 30 degrees of the nominal up
SOLVERS = ("ipopt", "lbfgsb")
THETA_NAMES = ("tilt_a", "tilt_b", "offset", "kN", "dN", "dT")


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


@dataclass(frozen=True)
class Estimate:
    """The result of one estimation: the environment, the objective at it, the solver's
    verdict and statistics."""

    environment: Environment
    theta: np.ndarray
    objective: float
    solver: str
    success: bool
    status: str
    iterations: int
    wall_time: float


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
    a, b, offset, kN, dN, dT = (float(x) for x in theta)
    return Environment(plane_normal(a, b, up), offset, kN, dN, dT)


def theta_from_environment(env: Environment, up: np.ndarray) -> np.ndarray:
    return np.array([*tilt_angles(env.normal, up), env.offset, env.kN, env.dN, env.dT])


def theta_bounds(data: ContactData) -> tuple[np.ndarray, np.ndarray]:
    """Tilts within ``TILT_BOUND``, the offset within the range of heights the contact
    points visit, kN, dN, dT within the SPEC bounds."""
    heights = data.points @ (data.up / np.linalg.norm(data.up))
    low, high = float(np.nanmin(heights)) - 0.5, float(np.nanmax(heights))
    lower = np.array([-TILT_BOUND, -TILT_BOUND, low, KN_BOUNDS[0], DN_BOUNDS[0], DT_BOUNDS[0]])
    upper = np.array([TILT_BOUND, TILT_BOUND, high, KN_BOUNDS[1], DN_BOUNDS[1], DT_BOUNDS[1]])
    return lower, upper


def initial_theta(data: ContactData, objective: ca.Function | None = None) -> np.ndarray:
    """Level plane, mid-range stiffness and damping, and the offset that minimises the
    objective on a 5 mm grid from 10 cm below the lowest contact point to the 10th
    percentile of their heights. Both solvers start here: the objective is flat where no
    point touches the ground and steep where many sink in, so a poor offset can strand a
    bound-constrained quasi-Newton method on the flat side."""
    heights = data.points @ (data.up / np.linalg.norm(data.up))
    low, high = float(np.nanmin(heights)) - 0.1, float(np.nanpercentile(heights, 10.0))
    offsets = np.arange(low, high + 0.005, 0.005)
    thetas = np.array([[0.0, 0.0, o, 10.0, 2.0, 2.0] for o in offsets])
    objective = objective or objective_function(data)
    values = np.asarray(objective.map(len(offsets))(thetas.T)).ravel()
    return thetas[int(np.argmin(values))]


def _wrench_scale() -> np.ndarray:
    return np.array([1.0, 1.0, 1.0, 1 / TORQUE_LENGTH, 1 / TORQUE_LENGTH, 1 / TORQUE_LENGTH])


def contact_forces(data: ContactData, theta, law: ContactLaw = ContactLaw()):
    """Contact forces (N) at every frame and point for ``theta``: (T, Nc, 3) in numpy,
    or a casadi (3 Nc, T) matrix when ``theta`` is symbolic."""
    if isinstance(theta, (ca.SX, ca.MX)):
        f = law.function(data.n_points, ca.SX).map(data.n_frames)
        normal = plane_normal(theta[0], theta[1], data.up)
        P = ca.DM(np.transpose(data.points, (2, 1, 0)).reshape(3, -1, order="F"))
        V = ca.DM(np.transpose(data.velocities, (2, 1, 0)).reshape(3, -1, order="F"))
        forces = f(P, V, normal, theta[2], theta[3], theta[4], theta[5])  # 3 x (Nc T)
        return ca.reshape(forces, 3 * data.n_points, data.n_frames) * data.mass
    env = environment_from_theta(theta, data.up)
    out = np.empty_like(data.points)
    for k in range(data.n_frames):
        out[k] = law.numpy(data.points[k].T, data.velocities[k].T, env.normal, env.offset,
                           env.kN, env.dN, env.dT).T * data.mass
    return out


def root_wrenches(data: ContactData, theta, law: ContactLaw = ContactLaw()) -> np.ndarray:
    """Root force (N) and torque (N m) per frame, (T, 6), with the contact of ``theta``."""
    forces = contact_forces(data, np.asarray(theta, float), law).reshape(data.n_frames, -1)
    return data.root0 + np.einsum("tij,tj->ti", data.maps, forces)


def objective_function(data: ContactData, law: ContactLaw = ContactLaw()) -> ca.Function:
    """theta -> mean over frames of |w_root|^2 (N^2), as a casadi Function."""
    theta = ca.MX.sym("theta", len(THETA_NAMES))
    forces = ca.vec(contact_forces(data, theta, law))  # frame-major stack of 3 Nc forces
    scale = _wrench_scale()
    blocks = [ca.DM(data.maps[k] * scale[:, None]) for k in range(data.n_frames)]
    wrenches = ca.DM((data.root0 * scale).ravel()) + ca.diagcat(*blocks) @ forces
    return ca.Function("root_objective", [theta], [ca.sumsqr(wrenches) / data.n_frames], ["theta"], ["objective"])


def estimate(data: ContactData, solver: str = "ipopt", guess: np.ndarray | None = None,
             law: ContactLaw = ContactLaw(), tol: float = 1e-10, max_iter: int = 500) -> Estimate:
    """Minimise (5.10) over theta within ``theta_bounds`` with ``solver``."""
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    lower, upper = theta_bounds(data)
    objective = objective_function(data, law)
    x0 = np.clip(initial_theta(data, objective) if guess is None else np.asarray(guess, float), lower, upper)
    start = time.perf_counter()
    if solver == "ipopt":
        layout = Layout()
        layout.add("theta", (1, len(THETA_NAMES)), lower=lower, upper=upper)
        w, v = layout.symbols()
        nlp = NLP(layout, w, ca.MX.sym("p", 0), objective(v["theta"].T), ca.MX(0, 1), np.zeros(0), np.zeros(0), {})
        # the adaptive barrier update halves IPOPT's iterations here (each costs an exact
        # Hessian, about 8 gradients for these 6 unknowns); the dense Hessian is built in
        # milliseconds instead of nlpsol's 0.4 s
        options = SolverOptions(tol=tol, max_iter=max_iter, extra={"mu_strategy": "adaptive"})
        solution = Solver(nlp, options, dense_hessian=True).solve(x0)
        theta, value = np.asarray(solution.w), solution.cost
        success, status, iterations = solution.success, solution.status, solution.iterations
    else:
        # on [0, 1] boxes: raw theta mixes radians, metres and 1/s^2, and unscaled the first
        # projected-gradient step lands on a corner of the box with no contact at all
        span = upper - lower
        gradient = objective.factory("gradient", ["theta"], ["objective", "grad:objective:theta"])

        def fun(z):
            f, g = gradient(lower + span * z)
            return float(f), np.asarray(g).ravel() * span

        result = minimize(fun, (x0 - lower) / span, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * len(x0),
                          options=dict(maxiter=max_iter * 20, ftol=1e-15, gtol=tol, maxcor=20))
        theta, value = lower + span * result.x, float(result.fun)
        success, status, iterations = bool(result.success), str(result.message), int(result.nit)
    wall = time.perf_counter() - start
    return Estimate(environment_from_theta(theta, data.up), np.asarray(theta, float), value, solver,
                    success, status, iterations, wall)


def explained_fraction(data: ContactData, theta) -> float:
    """1 - sum_t |f_root with contact| / sum_t |f_root without| (root forces, N)."""
    with_contact = np.linalg.norm(root_wrenches(data, theta)[:, :3], axis=1).sum()
    without = np.linalg.norm(data.root0[:, :3], axis=1).sum()
    return float(1.0 - with_contact / without)
