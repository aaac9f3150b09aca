"""Estimate the ground plane and the contact law from motion alone (thesis (5.9)-(5.10)).

With a free root the body is fully actuated, so at every frame the inverse dynamics gives
the joint torques and the root wrench (force and torque on the pelvis) that explain the
motion. The contact forces enter that wrench linearly::

    w_root(t; theta) = w0(t) + B(t) f(t; theta)

``w0`` is the root wrench with no contact, ``B = d w_root / d f`` (the same at every theta,
from the body's inverse dynamics) and ``f`` stacks the contact forces of
``dynamics.contact`` at the contact points' positions and velocities. The environment
theta = (plane tilt angles a, b, offset, kN, dN, dT) minimises the mean squared root
wrench (5.10) (``problems.contact.objective``; theta as in ``problems.contact.data``).

Two solvers of the same objective: IPOPT with exact first and second derivatives
(default), and scipy's L-BFGS-B with exact gradients, as the thesis did.

Impulse-momentum (``impulse=True``, IPOPT only). Over the clip the mean force along ``up``
the ground exerts must be m g + m (v_end - v_start) / duration, whatever the contact law
(``problems.contact.objective.impulse_gap``). It is imposed as an equality constraint, not
as a penalty in the objective: it is an exact law of mechanics, not a measurement with a
noise level to weigh against the root wrench residual, and a penalty would have to pick a
weight that trades one for the other. L-BFGS-B handles bounds only, so it minimises the
thesis's objective alone.

Tilt prior (``tilt_penalty``, ``tilt_centre``): the term ``tilt_penalty |(a, b) - tilt_centre|^2``
added to J, a Gaussian prior on the plane's tilt about the plane of the resting support
points (``problems.contact.support_plane``) or the file's ``up`` (centre (0, 0)), used when
the law's fit does not determine the plane (``problems.contact.uncertainty``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from dynamics.contact import DN_BOUNDS, DT_BOUNDS, KN_BOUNDS, ContactLaw
from ocp.layout import Layout
from ocp.solve import NLP, Solver, SolverOptions
from problems.contact.data import ContactData, Environment, environment_from_theta, plane_normal
from problems.contact.objective import THETA_NAMES, impulse_gap, objective_value

TILT_BOUND = np.radians(30.0)  # the ground is within 30 degrees of the nominal up
SOLVERS = ("ipopt", "lbfgsb")


@dataclass(frozen=True)
class Estimate:
    """The result of one estimation: the environment, the objective at it, the solver's
    verdict and statistics; ``trace`` (k, 2): seconds since the solver's setup began and
    the objective at each of its iterations; ``setup_time``: the seconds of that setup
    (building the solver's derivative graphs) before it began to iterate."""

    environment: Environment
    theta: np.ndarray
    objective: float
    solver: str
    success: bool
    status: str
    iterations: int
    wall_time: float
    trace: np.ndarray
    setup_time: float
    impulse: bool = False          # the impulse-momentum constraint was imposed
    tilt_penalty: float = 0.0      # coefficient of the tilt prior (N^2 / rad^2), 0 without
    tilt_centre: tuple[float, float] = (0.0, 0.0)  # tilt angles (rad) the prior is centred on


def theta_bounds(data: ContactData) -> tuple[np.ndarray, np.ndarray]:
    """Tilts within ``TILT_BOUND``, the offset within the range of heights the contact
    points visit, kN, dN, dT within the SPEC bounds."""
    heights = data.points @ (data.up / np.linalg.norm(data.up))
    low, high = float(np.nanmin(heights)) - 0.5, float(np.nanmax(heights))
    lower = np.array([-TILT_BOUND, -TILT_BOUND, low, KN_BOUNDS[0], DN_BOUNDS[0], DT_BOUNDS[0]])
    upper = np.array([TILT_BOUND, TILT_BOUND, high, KN_BOUNDS[1], DN_BOUNDS[1], DT_BOUNDS[1]])
    return lower, upper


def initial_theta(data: ContactData, objective: ca.Function,
                  tilt: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """The plane of tilt angles ``tilt`` (level by default), mid-range stiffness and damping, and the offset that minimises
    ``objective`` (theta -> J) on a 5 mm grid from 10 cm below the lowest contact point to
    the 10th percentile of their heights. Both solvers start here: the objective is flat
    where no point touches the ground and steep where many sink in, so a poor offset can
    strand a bound-constrained quasi-Newton method on the flat side."""
    heights = data.points @ plane_normal(tilt[0], tilt[1], data.up)
    low, high = float(np.nanmin(heights)) - 0.1, float(np.nanpercentile(heights, 10.0))
    offsets = np.arange(low, high + 0.005, 0.005)
    thetas = np.array([[tilt[0], tilt[1], o, 10.0, 2.0, 2.0] for o in offsets])
    values = np.asarray(objective.map(len(offsets))(thetas.T)).ravel()
    return thetas[int(np.argmin(values))]


def contact_forces(data: ContactData, theta: np.ndarray, law: ContactLaw = ContactLaw()) -> np.ndarray:
    """Contact forces (N) at every frame and point for ``theta``, (T, Nc, 3)."""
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


def penalised_objective(data: ContactData, law: ContactLaw = ContactLaw(), tilt_penalty: float = 0.0,
                        tilt_centre: tuple[float, float] = (0.0, 0.0)) -> ca.Function:
    """theta -> J(theta) + tilt_penalty |(a, b) - tilt_centre|^2, the objective the estimate minimises."""
    value = objective_value(data, law)
    if tilt_penalty == 0.0:
        return value
    theta = ca.MX.sym("theta", len(THETA_NAMES))
    prior = tilt_penalty * ca.sumsqr(theta[:2] - ca.DM(np.asarray(tilt_centre, float)))
    return ca.Function("root_objective_prior", [theta], [value(theta) + prior], ["theta"], ["objective"])


def estimate(data: ContactData, solver: str = "ipopt", guess: np.ndarray | None = None,
             law: ContactLaw = ContactLaw(), tol: float = 1e-10, max_iter: int = 500,
             impulse: bool = False, tilt_penalty: float = 0.0,
             tilt_centre: tuple[float, float] = (0.0, 0.0)) -> Estimate:
    """Minimise (5.10) over theta within ``theta_bounds`` with ``solver``.

    Both solvers work on z in [0, 1]^6, theta = lower + span z: raw theta mixes radians,
    metres and 1/s^2; unscaled, L-BFGS-B's first projected-gradient step lands on a corner
    of the box with no contact at all, and IPOPT regularises a badly scaled Hessian for
    longer. Both start from ``initial_theta`` (not timed); the timed part (``wall_time``,
    ``trace``) includes building each solver's own derivative graphs.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {SOLVERS}, got {solver!r}")
    if impulse and solver != "ipopt":
        raise ValueError("the impulse-momentum constraint needs the ipopt solver (L-BFGS-B handles bounds only)")
    lower, upper = theta_bounds(data)
    span = upper - lower
    value = penalised_objective(data, law, tilt_penalty, tilt_centre)
    if guess is None:
        x0 = initial_theta(data, value, tilt_centre)
    else:
        x0 = np.asarray(guess, float)
    x0 = np.clip(x0, lower, upper)
    start = time.perf_counter()
    if solver == "ipopt":
        layout = Layout()
        layout.add("z", (1, len(THETA_NAMES)), lower=np.zeros(len(span)), upper=np.ones(len(span)))
        w, v = layout.symbols()
        theta_z = lower + span * v["z"].T
        nlp = NLP.unconstrained(layout, w, ca.MX.sym("p", 0), value(theta_z))
        if impulse:
            nlp = NLP(layout, w, nlp.parameters, nlp.f, impulse_gap(data, law)(theta_z), np.zeros(1), np.zeros(1), {})
        # the adaptive barrier update saves a third of the iterations here
        options = SolverOptions(tol=tol, max_iter=max_iter, extra={"mu_strategy": "adaptive"})
        ipopt = Solver(nlp, options, dense_hessian=True, record_trace=True)
        built = time.perf_counter()
        solution = ipopt.solve((x0 - lower) / span)
        z, result = np.asarray(solution.w), solution.cost
        success, status, iterations = solution.success, solution.status, solution.iterations
        trace = solution.trace + np.array([built - start, 0.0])
    else:
        gradient = value.factory("gradient", ["theta"], ["objective", "grad:objective:theta"])
        built = time.perf_counter()
        rows: list[tuple[float, float]] = []

        def fun(z):
            f, g = gradient(lower + span * z)
            return float(f), np.asarray(g).ravel() * span

        def record(intermediate_result):
            rows.append((time.perf_counter() - start, float(intermediate_result.fun)))

        optimum = minimize(fun, (x0 - lower) / span, jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * len(x0),
                           callback=record, options=dict(maxiter=max_iter * 20, ftol=1e-15, gtol=tol, maxcor=20))
        z, result = optimum.x, float(optimum.fun)
        success, status, iterations = bool(optimum.success), str(optimum.message), int(optimum.nit)
        trace = np.array(rows).reshape(-1, 2)
    wall = time.perf_counter() - start
    theta = lower + span * z
    return Estimate(environment_from_theta(theta, data.up), theta, result, solver,
                    success, status, iterations, wall, trace, built - start, impulse, tilt_penalty,
                    tuple(float(x) for x in tilt_centre))


def explained_fraction(data: ContactData, theta) -> float:
    """1 - sum_t |f_root with contact| / sum_t |f_root without| (root forces, N)."""
    with_contact = np.linalg.norm(root_wrenches(data, theta)[:, :3], axis=1).sum()
    without = np.linalg.norm(data.root0[:, :3], axis=1).sum()
    return float(1.0 - with_contact / without)
