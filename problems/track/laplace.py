"""A Gauss-Newton (Laplace) independence move for the tracker's annealed update: an MCMC
kernel that leaves p(s_t | s_{t-1}) g_t(s_t)^beta invariant and jumps each particle to
where the likelihood is, not by a random walk of the cloud's size.

Why: the keypoint likelihood is far sharper than the prior's one-frame spread and the cloud
can sit a few cm off its mode along the viewing ray; the block random-walk moves
(``moves.metropolis``) step by the cloud's own sd, so a cloud that is biased stays biased.
The per-frame keypoint fit of the same body (Gauss-Newton on the reprojection) lands nearer
the truth than the filter (walk, first 2 s: 172 / 62 mm abs / rel against the filter's
213 / 99 mm over the clip), so the proposal is built from a Gauss-Newton linearisation.

The tempered target of particle i over its D moved DOFs v is, with the (3.17) transition's
mean b_i and sd s_i (a diagonal Gaussian, truncated to the limits) and the likelihood's
whitened residuals e(v) (dimensionless) with robust (IRLS) weights w
(``KeypointLikelihood.residuals``: log g = const - sum_k (nu + 2)/2 log(1 + |e_k|^2 / nu),
whose gradient is exactly -sum_k w_k e_k de_k, w_k = (nu + 2) / (nu + |e_k|^2)):

    log pi_i(v) = -1/2 |(v - b_i) / s_i|^2 + beta log g(v).

Linearised at a point z_i (e(v) ~ e(z_i) + J_i (v - z_i), weights held at z_i), log pi_i is
the Gaussian N(mu_i, Lambda_i^-1), Lambda_i = diag(1 / s_i^2) + beta J_i^T W J_i,
Lambda_i mu_i = b_i / s_i^2 + beta J_i^T W (J_i z_i - e(z_i)). The move proposes
v' ~ N(mu_i, Lambda_i^-1) (an independence proposal: it does not depend on the current v_i)
and accepts with the Metropolis-Hastings ratio pi(v') q(v) / (pi(v) q(v')) on the exact
(truncated, Student-t) target, so the target stays exact whatever the linearisation's
quality; z_i is a function of the population and of the particle's fixed history (the
cloud's mean, refined by Gauss-Newton steps), never of v_i, as the random-walk moves' scale.
DOFs a particle may not move (``movable`` False, or a zero transition sd) are held: the
proposal is the Gaussian's conditional given them. The Jacobian is by forward differences
(``FD_STEP``) of the residuals, vectorised over particles.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

FD_STEP = 1e-5
"""Forward-difference step of the residual Jacobian (rad or m): the body's joints are
smooth in its DOFs, residuals ~1 per px, so the truncation error is ~1e-5 of a residual."""

Residuals = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``residuals(values (M, D), rows (M,)) -> (e (M, R), w (M, R))``: whitened residuals and
robust weights of the likelihood at the DOF values of particles ``rows``."""


def jacobian(residuals: Residuals, points: np.ndarray, rows: np.ndarray, columns: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(e (M, R), w (M, R), J (M, R, D)) at ``points`` (M, D): forward differences in ``columns``
    (the other columns of J are 0), all M x (1 + len(columns)) evaluations in one call."""
    m, d = points.shape
    shifted = np.repeat(points[None], 1 + len(columns), axis=0)  # (1 + C, M, D)
    for k, c in enumerate(columns):
        shifted[k + 1, :, c] += FD_STEP
    e, w = residuals(shifted.reshape(-1, d), np.tile(rows, 1 + len(columns)))
    e = e.reshape(1 + len(columns), m, -1)
    jac = np.zeros((m, e.shape[2], d))
    jac[:, :, columns] = np.moveaxis((e[1:] - e[:1]) / FD_STEP, 0, 2)
    return e[0], w.reshape(1 + len(columns), m, -1)[0], jac


def gaussian(base: np.ndarray, scale: np.ndarray, mask: np.ndarray, beta: float, z: np.ndarray, e: np.ndarray,
             w: np.ndarray, jac: np.ndarray, held: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mean (N, D), precision (N, D, D)) of the linearised tempered target (module doc),
    conditional on the held values ``held`` (N, D) where ``mask`` (N, D) is False (there the
    mean is the held value and the precision the identity, decoupled)."""
    n, d = base.shape
    p = np.where(mask, 1.0 / np.where(mask, scale, 1.0) ** 2, 0.0)
    jw = jac * w[:, :, None]
    lam = beta * np.einsum("nrd,nre->nde", jw, jac)
    lam[:, np.arange(d), np.arange(d)] += p
    h = p * base + beta * np.einsum("nrd,nr->nd", jw, np.einsum("nrd,nd->nr", jac, z) - e)
    h = h - np.einsum("nde,ne->nd", lam, np.where(mask, 0.0, held))
    both = mask[:, :, None] & mask[:, None, :]
    lam = np.where(both, lam, 0.0)
    lam[:, np.arange(d), np.arange(d)] += ~mask
    mean = np.linalg.solve(lam, np.where(mask, h, 0.0)[..., None])[..., 0]
    return np.where(mask, mean, held), lam


def refine(point: np.ndarray, base: np.ndarray, scale: np.ndarray, mask: np.ndarray, beta: float,
           residuals: Residuals, log_target: Callable[[np.ndarray], float], row: int, iterations: int) -> np.ndarray:
    """``iterations`` Gauss-Newton steps from ``point`` (D,) on the tempered target of one
    particle's history ``base``/``scale``/``mask`` (D,), each step halved until the exact
    ``log_target(v)`` increases (else the point stays): the linearisation point of the move."""
    columns = np.nonzero(mask)[0]
    rows = np.array([row])
    z, current = point.copy(), log_target(point)
    for _ in range(iterations):
        e, w, jac = jacobian(residuals, z[None], rows, columns)
        mean, _ = gaussian(base[None], scale[None], mask[None], beta, z[None], e, w, jac, z[None])
        step = mean[0] - z
        for _ in range(6):
            trial = log_target(z + step)
            if trial > current:
                z, current = z + step, trial
                break
            step = 0.5 * step
    return z


def laplace_move(value: np.ndarray, base: np.ndarray, scale: np.ndarray, movable: np.ndarray,
                 log_prior: Callable[[np.ndarray], np.ndarray], log_g: np.ndarray, beta: float,
                 evaluate: Callable[[np.ndarray, np.ndarray], np.ndarray], residuals: Residuals,
                 points: np.ndarray, shared: bool, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """One independence Metropolis-Hastings move of every particle's ``value`` (N, D) (module
    doc), linearised at ``points`` (N, D) (functions of the population); ``shared``: the
    residuals' Jacobian does not depend on the particle (only on the values), so one
    Jacobian at ``points[0]`` serves all. ``log_prior(values) -> (N,)`` is the exact (truncated)
    transition density, ``evaluate(values, rows mask) -> log g``. Returns (value, log_g,
    acceptance rate among the movable particles). ``shared`` needs equal ``points`` rows."""
    n, d = value.shape
    mask = movable & (scale > 0)
    active = mask.any(axis=1)
    if not active.any():
        return value, log_g, 0.0
    columns = np.nonzero(mask.any(axis=0))[0]
    if shared:  # one Jacobian; the residuals themselves per particle (they may use its history)
        _, _, jac = jacobian(residuals, points[:1], np.zeros(1, dtype=int), columns)
        jac = np.broadcast_to(jac, (n,) + jac.shape[1:])
        e, w = residuals(points, np.arange(n))
    else:
        e, w, jac = jacobian(residuals, points, np.arange(n), columns)
    mean, lam = gaussian(base, scale, mask, beta, points, e, w, jac, value)
    chol = np.linalg.cholesky(lam)
    noise = np.where(mask, rng.standard_normal((n, d)), 0.0)
    proposal = mean + np.linalg.solve(np.swapaxes(chol, 1, 2), noise[..., None])[..., 0]
    proposal = np.where(mask, proposal, value)

    def log_q(v: np.ndarray) -> np.ndarray:
        r = np.where(mask, v - mean, 0.0)
        return -0.5 * np.einsum("nd,nde,ne->n", r, lam, r)

    old_lp, new_lp = log_prior(value), log_prior(proposal)
    ok = active & np.isfinite(new_lp)
    new_g = np.full(n, -np.inf)
    if ok.any():
        new_g[ok] = evaluate(proposal[ok], ok)
    with np.errstate(invalid="ignore"):
        log_ratio = new_lp - old_lp + beta * (new_g - log_g) + log_q(value) - log_q(proposal)
    accept = ok & np.isfinite(new_g) & (np.log(rng.random(n)) < np.nan_to_num(log_ratio, nan=-np.inf))
    value, log_g = value.copy(), log_g.copy()
    value[accept], log_g[accept] = proposal[accept], new_g[accept]
    return value, log_g, float(accept[active].mean())
