"""The quadratic models of a smoother stage (:mod:`problems.smooth.stage`): the Newton
decrement with the inertia that makes it a certificate, the positive part of symmetric
blocks (the ``projected`` Hessian), and IPOPT's Hessian callback in a given mode."""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def positive_part(blocks: np.ndarray) -> np.ndarray:
    """Each symmetric block of ``blocks`` (..., k, k) projected onto its nonnegative
    eigenvalues: V max(w, 0) V^T (the nearest positive semidefinite matrix in Frobenius norm)."""
    w, V = np.linalg.eigh(blocks)
    return np.matmul(V * np.maximum(w, 0.0)[..., None, :], np.swapaxes(V, -1, -2))


class HessianCallback(ca.Callback):
    """hess_lag(x, p, lam_f, lam_g) -> lam_f * (upper triangle of the stage's Hessian in
    ``mode``: one of ``HESSIANS``)."""

    def __init__(self, stage, mode: str):
        ca.Callback.__init__(self)
        self._stage, self._mode = stage, mode
        self.construct(f"smooth_hessian_{mode.replace('-', '_')}", {})

    def get_n_in(self) -> int:
        return 4

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ("x", "p", "lam_f", "lam_g")[i]

    def get_name_out(self, i: int) -> str:
        return "triu_hess_gamma_x_x"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        s = self._stage
        return ca.Sparsity.dense((s.n_x, s.n_p, 1, 0)[i], 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._stage.assembly.sparsity

    def eval(self, arg):
        x = np.asarray(arg[0]).ravel()
        p = np.asarray(arg[1]).ravel()
        lam_f = float(arg[2])
        return [ca.DM(self._stage.assembly.sparsity, lam_f * self._stage.hessian_nonzeros(x, p, exact=self._mode))]


def newton_decrement(H: sp.csc_matrix, rhs: np.ndarray) -> tuple[float, bool | None]:
    """(rhs^T H^-1 rhs / 2, whether H is indefinite, None where that is not known) for a
    sparse symmetric H. The natural
    order without pivoting keeps the band (frames) and the arrow (theta last): 0.2 s for 4 s
    at 120 Hz against 4 s for SuperLU's default; unpivoted, H = L D L^T with D = diag(U), so
    the pivots' signs are H's inertia. The pivoted solve is the fallback if that is not
    accurate (then the inertia is not known here: None)."""
    try:
        lu = spla.splu(H, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        step = lu.solve(rhs)
        unpivoted = np.array_equal(lu.perm_r, np.arange(len(rhs))) and np.array_equal(lu.perm_c, lu.perm_r)
        indefinite = bool(np.any(lu.U.diagonal() < 0)) if unpivoted else None
    except RuntimeError:                      # an exactly zero pivot
        step, indefinite = np.full_like(rhs, np.nan), None
    if not np.all(np.isfinite(step)) or np.linalg.norm(H @ step - rhs) > 1e-8 * np.linalg.norm(rhs):
        step, indefinite = spla.spsolve(H, rhs), None
    return float(0.5 * rhs @ step), indefinite
