"""The quadratic models of a smoother stage (:mod:`problems.smooth.stage`): the Newton
decrement with the inertia that makes it a certificate, the positive part of symmetric
blocks (the ``projected`` Hessian), IPOPT's Hessian callback in a given mode and its
gradient callback (the last point's gradient kept)."""

from __future__ import annotations

from typing import Callable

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
    ``mode``: one of ``HESSIANS``), written straight into casadi's result buffer (a DM
    built from the 1.1 million nonzeros of 4 s at 120 Hz cost 0.36 s of a 2.1 s call).
    With ``lag`` k > 1 the Hessian is evaluated at every k-th call only and the last one
    evaluated is given in between (IPOPT's steps then come from a Hessian up to k - 1 iterates
    old; the gradient and the stage's certificate stay exact; k = 2 measured slower overall:
    twice the iterations, results/bench/smooth_levers.md)."""

    def __init__(self, stage, mode: str, lag: int = 1):
        ca.Callback.__init__(self)
        if not (isinstance(lag, int) and lag >= 1):
            raise ValueError(f"lag must be an integer >= 1, got {lag!r}")
        self._stage, self._mode, self._lag = stage, mode, lag
        self._calls, self._held = 0, None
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

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        x, p = np.frombuffer(arg[0], dtype=float), np.frombuffer(arg[1], dtype=float)
        lam_f = float(np.frombuffer(arg[2], dtype=float)[0])
        if self._held is None or self._calls % self._lag == 0:
            self._held = self._stage.hessian_nonzeros(x, p, exact=self._mode)      # read only, not reused
        self._calls += 1
        np.multiply(self._held, lam_f, out=np.frombuffer(res[0], dtype=float))
        return 0


class GradientCallback(ca.Callback):
    """IPOPT's grad_f(x, p) -> (f, df/dx) from ``evaluate`` (x, p) -> (f, gradient array) on
    ``n_x`` unknowns and ``n_p`` parameters, the last point's result kept: casadi's IPOPT
    interface asks for the gradient at every iterate twice (IPOPT's own count is half of
    casadi's: 9 of 19 calls in 8 iterations of 0.5 s of the walk), and the stage's monitor a
    third time. :meth:`value_and_gradient` serves the stage's own calls."""

    def __init__(self, evaluate: Callable[[np.ndarray, np.ndarray], tuple[float, np.ndarray]], n_x: int, n_p: int):
        ca.Callback.__init__(self)
        self._evaluate, self._sizes = evaluate, (int(n_x), int(n_p))
        self._key: bytes | None = None
        self._value, self._grad = 0.0, np.empty(n_x)
        self.construct("smooth_energy_gradient", {})

    def get_n_in(self) -> int:
        return 2

    def get_n_out(self) -> int:
        return 2

    def get_name_in(self, i: int) -> str:
        return ("x", "p")[i]

    def get_name_out(self, i: int) -> str:
        return ("f", "grad_f_x")[i]

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._sizes[i], 1)

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense((1, self._sizes[0])[i], 1)

    def value_and_gradient(self, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
        """(f, gradient) at (x, p): the kept one where (x, p) is the last point asked for,
        bit for bit as a fresh evaluation; the gradient array is this object's (read only)."""
        x, p = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(p, dtype=float)
        key = x.tobytes() + p.tobytes()
        if key != self._key:
            self._key = None
            f, g = self._evaluate(x, p)
            self._value, self._grad = float(f), np.asarray(g, dtype=float).ravel()
            self._key = key
        return self._value, self._grad

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        f, g = self.value_and_gradient(np.frombuffer(arg[0], dtype=float), np.frombuffer(arg[1], dtype=float))
        for out, value in zip(res, (f, g)):
            if out is not None:                       # an output casadi does not ask for
                np.frombuffer(out, dtype=float)[:] = value
        return 0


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
