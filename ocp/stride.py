"""The stride map of a hybrid walker, its fixed points (limit cycles) and their stability.

The stride map S takes a state just after heel strike to the state just after the next
heel strike (with the legs relabelled), by adaptive simulation with event location
(``ocp.simulate.simulate``). Its fixed points are cyclic gaits; the eigenvalues of its
Jacobian are the gait's Floquet multipliers. The Jacobian comes from the integrator's
sensitivities (variational equation plus saltation matrices at the events, one
simulation: ``ocp.simulate``) or, as an independent check, from central differences of
2 n re-simulations.
Perturbing the initial state along the flow leaves the next post-impact state unchanged,
so one multiplier is always ~0; the gait is stable when all lie inside the unit circle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocp.hybrid_events import HybridModel, HybridTrajectory
from ocp.simulate import simulate


@dataclass(frozen=True)
class Stride:
    """One step from ``x0``: the state before (``x_minus``) and after (``x_plus``) the
    heel strike that ends it, its ``period`` (s), ``step_length`` (forward move of the
    stance origin, m) and the trajectory."""

    x0: np.ndarray
    x_minus: np.ndarray
    x_plus: np.ndarray
    period: float
    step_length: float
    trajectory: HybridTrajectory


class NoHeelStrike(RuntimeError):
    """The walker did not reach a heel strike within the allowed time."""


def stride(model: HybridModel, x0: np.ndarray, p: np.ndarray, t_max: float = 10.0, **options) -> Stride:
    """Simulate one step; raises ``NoHeelStrike`` when none occurs before ``t_max`` s."""
    trajectory = simulate(model, x0, p, t_max, max_impacts=1, **options)
    strikes = trajectory.heel_strikes
    if not strikes:
        raise NoHeelStrike(f"no heel strike within {t_max} s")
    strike = strikes[0]
    return Stride(
        np.asarray(x0, dtype=float), strike.x_minus, strike.x_plus, strike.time,
        float(model.origin_shift(strike.x_minus)), trajectory,
    )


def held_limit_rows(model: HybridModel, x0: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    """Rows C of the linear constraints C dx = 0 that perturbations of ``x0`` must keep:
    for every joint limit held at ``x0`` (on its boundary with no velocity into it), the
    pose and the velocity along its normal. States next to the limit cycle satisfy them
    (the post-impact stop puts them there), and the stride map is not smooth across them."""
    q = model.n_q
    rows = []
    g = np.asarray(model.limit_values(x0)).ravel() if model.n_limits else np.zeros(0)
    for j in range(model.n_limits):
        a = model.limit_rows[j]
        if abs(g[j]) <= tol and abs(a @ x0[q:]) <= tol:
            rows.append(np.concatenate([a, np.zeros(q)]))
            rows.append(np.concatenate([np.zeros(q), a]))
    return np.array(rows).reshape(-1, 2 * q)


JACOBIAN_METHODS = ("sensitivity", "differences")


def stride_jacobian(model: HybridModel, x0: np.ndarray, p: np.ndarray, step: float = 1e-6,
                    constraints: np.ndarray | None = None, method: str = "sensitivity", **options) -> np.ndarray:
    """The stride map's Jacobian: by the integrator's sensitivities (``method``
    'sensitivity', one simulation) or central differences of adaptive re-simulations
    ('differences', 2 n simulations, relative step ``step``).

    With ``constraints`` C (m, nx), perturbations are restricted to the subspace C dx = 0
    and the Jacobian is returned in an orthonormal basis B of that subspace: B^T (dS/dx) B.
    """
    if method not in JACOBIAN_METHODS:
        raise ValueError(f"method must be one of {JACOBIAN_METHODS}, got {method!r}")
    x0 = np.asarray(x0, dtype=float)
    if constraints is None or len(constraints) == 0:
        basis = np.eye(len(x0))
    else:
        _, sv, vt = np.linalg.svd(np.atleast_2d(constraints))
        rank = int(np.sum(sv > 1e-12 * sv.max()))
        basis = vt[rank:].T
    if method == "sensitivity":
        return basis.T @ stride_sensitivity(model, x0, p, **options) @ basis
    columns = []
    for direction in basis.T:
        plus = stride(model, x0 + step * direction, p, **options).x_plus
        minus = stride(model, x0 - step * direction, p, **options).x_plus
        columns.append((plus - minus) / (2 * step))
    return basis.T @ np.column_stack(columns)


def stride_sensitivity(model: HybridModel, x0: np.ndarray, p: np.ndarray, t_max: float = 10.0,
                       **options) -> np.ndarray:
    """d x_plus / d x0 of one step from the integrator's sensitivities (nx, nx)."""
    trajectory = simulate(model, x0, p, t_max, max_impacts=1, sensitivity=True, **options)
    if not trajectory.heel_strikes:
        raise NoHeelStrike(f"no heel strike within {t_max} s")
    return trajectory.sensitivity


def floquet_multipliers(jacobian: np.ndarray) -> np.ndarray:
    """Eigenvalues of the stride-map Jacobian, largest magnitude first."""
    eigenvalues = np.linalg.eigvals(jacobian)
    return eigenvalues[np.argsort(-np.abs(eigenvalues))]


@dataclass(frozen=True)
class LimitCycle:
    x0: np.ndarray
    stride: Stride
    jacobian: np.ndarray
    residual: float
    iterations: int

    @property
    def multipliers(self) -> np.ndarray:
        return floquet_multipliers(self.jacobian)

    @property
    def stable(self) -> bool:
        return bool(np.max(np.abs(self.multipliers)) < 1.0)


def find_limit_cycle(
    model: HybridModel, x0: np.ndarray, p: np.ndarray, tol: float = 1e-10, max_iter: int = 20, **options
) -> LimitCycle:
    """Newton's method on S(x) - x = 0 with finite-difference Jacobians.

    Raises RuntimeError when it does not converge to ``tol`` (max-norm residual).
    """
    x = np.asarray(x0, dtype=float)
    for iteration in range(1, max_iter + 1):
        s = stride(model, x, p, **options)
        residual = s.x_plus - x
        J = stride_jacobian(model, x, p, **options)
        if np.max(np.abs(residual)) < tol:
            return LimitCycle(x, s, J, float(np.max(np.abs(residual))), iteration)
        x = x - np.linalg.solve(J - np.eye(len(x)), residual)
    raise RuntimeError(f"no limit cycle: residual {np.max(np.abs(residual)):.3g} after {max_iter} Newton steps")


def polish_fixed_point(model: HybridModel, x0: np.ndarray, p: np.ndarray, constraints: np.ndarray | None = None,
                       tol: float = 1e-10, max_iter: int = 8, first: Stride | None = None,
                       **options) -> tuple[np.ndarray, Stride, np.ndarray, int]:
    """Refine an approximate periodic state towards a fixed point of the exact stride map.

    Chord-Newton on S(x) - x = 0 within the subspace C dx = 0 of held joint limits (see
    ``held_limit_rows``), with the finite-difference Jacobian taken once at ``x0``. A step
    is kept only if it lowers the residual (the map is only piecewise smooth: a step may
    change the event sequence), so the result is never worse than ``x0``.
    ``first``: the stride from ``x0`` when the caller has it already (saves one simulation).
    Returns (best x, stride at it, reduced Jacobian at x0, iterations).
    """
    x0 = np.asarray(x0, dtype=float)
    if constraints is None or len(constraints) == 0:
        basis = np.eye(len(x0))
    else:
        _, sv, vt = np.linalg.svd(np.atleast_2d(constraints))
        basis = vt[int(np.sum(sv > 1e-12 * sv.max())):].T
    jacobian = stride_jacobian(model, x0, p, constraints=constraints, **options)
    step_matrix = jacobian - np.eye(basis.shape[1])
    x, best = x0.copy(), (first if first is not None else stride(model, x0, p, **options))
    error = np.max(np.abs(best.x_plus - x))
    iteration = 0
    for iteration in range(1, max_iter + 1):
        if error < tol:
            break
        candidate = x - basis @ np.linalg.solve(step_matrix, basis.T @ (best.x_plus - x))
        try:
            trial = stride(model, candidate, p, **options)
        except NoHeelStrike:
            break
        trial_error = np.max(np.abs(trial.x_plus - candidate))
        if trial_error >= error:
            break
        x, best, error = candidate, trial, trial_error
    return x, best, jacobian, iteration
