"""Newton polish of a smoother stage's end point (:mod:`problems.smooth.stage`): Newton steps
with the exact Hessian, modified only where it is indefinite, each stopping test the
certificate itself (the exact Newton decrement with the exact Hessian positive definite).

Why not IPOPT with the exact Hessian (``polish="exact"``): where the exact Hessian is
indefinite IPOPT adds delta I to all of it until the inertia is right, and at a stage's end
its most negative eigenvalue is about -1e9 (bench/smooth_curvature: -1.31e9 against a lowest
Gauss-Newton eigenvalue of 52 on 1 s of the walk at 60 Hz), so every other direction's step
is shrunk by that shift. Here H = L D L^T is factored without pivoting (the band and the
arrow kept: :func:`problems.smooth.newton.newton_decrement`), and the step solves with
L |D| L^T (Gill and Murray's modification: the negative pivots' signs flipped, the
positive part of the model untouched), backtracked on the energy itself (Armijo, halving).

The decrement reported per iteration is the model's g^T H^-1 g / 2 where every pivot is
positive (the certificate: inf otherwise) and the positive pivots' share of the modified
model's decrease (energy units) for the record.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

ARMIJO = 1e-4
"""Sufficient-decrease fraction of the modified model's predicted decrease along the step."""
HALVINGS = 30
"""Backtracking halvings of a step before the polish gives up (2^-30 of the Newton step)."""
SHORT = 0.125
"""Where the modified step is cut below this fraction, the positive step is tried too and the
lower energy kept."""
CONVERGED = "Converged_Exact_Newton_Decrement"
"""The certificate met (the same status as the stage monitor's)."""
NO_DESCENT = "Newton_Polish_No_Descent"
"""No step of the modified Newton direction lowers the energy (halved ``HALVINGS`` times)."""
NOT_FACTORED = "Newton_Polish_Pivoting_Needed"
"""Neither the exact nor the Gauss-Newton Hessian factored accurately without pivoting (an
iteration whose exact one did not takes the Gauss-Newton step: negative pivots -1, no
certificate)."""
CAP = "Newton_Polish_Iteration_Cap"
"""The certificate not met within the polish's iterations."""


class PolishedStage(Protocol):
    """What the polish uses of a :class:`problems.smooth.stage.Stage`."""

    n_x: int
    tolerance: float
    assembly: object          # its ``sparsity`` (casadi): the Hessian's upper triangle

    def value(self, x: np.ndarray, p: np.ndarray) -> float: ...

    def value_and_gradient(self, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]: ...

    def hessian_nonzeros(self, x: np.ndarray, p: np.ndarray, exact: bool | str | None = None) -> np.ndarray: ...


@dataclass(frozen=True)
class PolishIterate:
    """One polish iteration: energy before the step, the certificate there (inf where H is
    not positive definite), the number of negative pivots, the positive pivots' decrement
    and the step fraction taken (0: none; negative: of the positive step)."""

    energy: float
    certificate: float
    negative: int
    positive_decrement: float
    fraction: float


def modified_newton(H: sp.csc_matrix, g: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, int, float] | None:
    """(step, positive step, certificate, negative pivots, positive pivots' decrement) for the
    symmetric sparse ``H`` and gradient ``g``: step = -(L |D| L^T)^-1 g from the unpivoted
    H = L D L^T, the positive step the same with the negative pivots' components of L^-1 g
    left out (no step along them), certificate g^T H^-1 g / 2 where every pivot is positive
    and H step = -g to 1e-8 (inf otherwise); None where the unpivoted factorization is not
    accurate to 1e-6 (a zero or tiny pivot) or the step is not a descent direction."""
    try:
        lu = spla.splu(H, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:
        return None
    n = len(g)
    if not (np.array_equal(lu.perm_r, np.arange(n)) and np.array_equal(lu.perm_c, np.arange(n))):
        return None
    L, U = lu.L.tocsr(), lu.U.tocsr()
    d = U.diagonal()
    y = spla.spsolve_triangular(L, g, lower=True, unit_diagonal=True)
    step = -spla.spsolve_triangular(U, np.sign(d) * y, lower=False)
    only = step if np.all(d > 0) else -spla.spsolve_triangular(U, np.where(d > 0, y, 0.0), lower=False)
    if not (np.all(np.isfinite(step)) and np.all(np.isfinite(only))):
        return None
    # the factorization is accurate where L D L^T step is H step (then L |D| L^T step = -g)
    z = L.T @ step
    H_step = H @ step
    if np.linalg.norm(L @ (d * z) - H_step) > 1e-6 * np.linalg.norm(L @ (np.abs(d) * z)) or not g @ step < 0:
        return None
    negative = int(np.sum(d < 0))
    positive = float(0.5 * np.sum(np.where(d > 0, y**2 / np.where(d > 0, d, 1.0), 0.0)))
    accurate = np.linalg.norm(H_step + g) <= 1e-8 * np.linalg.norm(g)
    certificate = positive if negative == 0 and accurate else math.inf
    return step, only, certificate, negative, positive


def polish(stage: PolishedStage, x: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
           iterations: int) -> tuple[np.ndarray, str, int, float, list[PolishIterate]]:
    """At most ``iterations`` modified Newton steps (module docstring) of ``stage``'s energy
    from ``x`` within the bounds: (x, status, iterations taken, the certificate at x,
    per-iteration record). Stops as soon as the certificate is within the stage's tolerance
    (``stage.tolerance`` relative to the energy, at least 1): status ``CONVERGED``."""
    x = np.clip(np.asarray(x, float), lbx, ubx)
    history: list[PolishIterate] = []
    certificate = math.inf
    for k in range(iterations + 1):
        f, g = stage.value_and_gradient(x, p)
        g = g.copy()
        held = ((x <= lbx + 1e-9) & (g > 0)) | ((x >= ubx - 1e-9) & (g < 0)) | (lbx >= ubx)
        free = np.flatnonzero(~held)
        s = stage.assembly.sparsity
        upper = sp.csc_matrix((stage.hessian_nonzeros(x, p, exact="exact"), s.row(), s.colind()),
                              shape=(stage.n_x, stage.n_x))
        H = (upper + sp.triu(upper, 1).T).tocsc()[free][:, free]
        H = (H + sp.identity(len(free)) * (1e-12 * max(abs(H.diagonal()).max(), 1.0))).tocsc()
        model = modified_newton(H, g[free])
        if model is None:
            # the unpivoted factorization failed: a Gauss-Newton step (positive semidefinite) instead
            upper = sp.csc_matrix((stage.hessian_nonzeros(x, p, exact="gauss-newton"), s.row(), s.colind()),
                                  shape=(stage.n_x, stage.n_x))
            G = (upper + sp.triu(upper, 1).T).tocsc()[free][:, free]
            model = modified_newton((G + sp.identity(len(free)) * (1e-12 * max(abs(G.diagonal()).max(), 1.0))).tocsc(),
                                    g[free])
            if model is None:
                return x, NOT_FACTORED, k, math.inf, history
            model = (*model[:2], math.inf, -1, model[4])
        step, only, certificate, negative, positive = model
        scale = stage.tolerance * max(1.0, abs(f))
        if certificate <= scale:
            history.append(PolishIterate(f, certificate, negative, positive, 0.0))
            return x, CONVERGED, k, certificate, history
        if k == iterations:
            history.append(PolishIterate(f, certificate, negative, positive, 0.0))
            return x, CAP, k, certificate, history
        tried = [_backtrack(stage, x, p, free, lbx, ubx, step, float(g[free] @ step), f)]
        if negative and tried[0][0] < SHORT:
            # the flipped pivots' part of the step cut it short: the step without it too
            tried.append(_backtrack(stage, x, p, free, lbx, ubx, only, float(g[free] @ only), f))
        best = min(range(len(tried)), key=lambda i: tried[i][2])
        fraction, trial, _ = tried[best]
        if trial is None:
            history.append(PolishIterate(f, certificate, negative, positive, 0.0))
            return x, NO_DESCENT, k, certificate, history
        history.append(PolishIterate(f, certificate, negative, positive, fraction if best == 0 else -fraction))
        x = trial
    raise AssertionError("unreachable")


def _backtrack(stage: PolishedStage, x: np.ndarray, p: np.ndarray, free: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
               step: np.ndarray, slope: float, f: float) -> tuple[float, np.ndarray | None, float]:
    """(fraction, point, energy) of the first halving of ``step`` (from 1) over the free
    unknowns that meets Armijo's test from energy ``f`` with directional derivative
    ``slope``; (0, None, inf) where none of ``HALVINGS`` does."""
    fraction = 1.0
    for _ in range(HALVINGS):
        trial = x.copy()
        trial[free] = np.clip(x[free] + fraction * step, lbx[free], ubx[free])
        value = stage.value(trial, p)
        if value <= f + ARMIJO * fraction * slope:
            return fraction, trial, value
        fraction *= 0.5
    return 0.0, None, math.inf
