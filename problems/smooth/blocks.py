"""A smoother stage's per-window blocks at one point, evaluated once for the gradient and
the Hessian (:class:`WindowBlocks`), and the energy's gradient assembled from them.

IPOPT asks for the gradient at every new iterate and then for the Hessian at the same
point; both need the same blocks (:func:`problems.smooth.hessian.window_functions`): per
frame (q_t, theta) and per frame pair the value, gradient and Hessian of the frame and
slide terms, per three frames the stacked inverse-dynamics residual y_t and its Jacobian
J_t. With E_root + E_smooth + E_foot = 1/2 y^T Q y (Q constant and banded:
:mod:`problems.smooth.hessian`) the gradient there is sum_t J_t^T mu_t with mu = Q y, and
the Gauss-Newton Hessian sum_t J_t^T Q J_t: evaluating the blocks once for both costs the
Hessian's evaluation alone, where casadi's reverse mode of the mapped energy cost 0.44 s
per gradient more (4 s of the run at 120 Hz, 481 frames). Unknowns and parameters as
:class:`problems.smooth.stage.Stage`'s.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np


def multipliers(y: np.ndarray, n_tau: int, curvature: np.ndarray) -> np.ndarray:
    """mu = Q y (T-2, rows) for the stacked residuals ``y`` (T-2, rows): the torque (and
    feet's force) rows by the second differences of their half squared first differences,
    the others by ``curvature`` (their weights)."""
    s = y[:, :n_tau]
    lam = np.zeros_like(s)
    diff = s[1:] - s[:-1]
    lam[1:] += diff
    lam[:-1] -= diff
    return np.concatenate([lam, y[:, n_tau:] * curvature[n_tau:]], axis=1)


class WindowBlocks:
    """The blocks of ``stage`` at the last (x, p) asked for (:meth:`at`); the arrays are the
    mapped Functions' own buffers, valid until the blocks are evaluated at another point."""

    def __init__(self, stage):
        self._stage = stage
        self._key: bytes | None = None
        self._blocks: SimpleNamespace | None = None

    def at(self, x: np.ndarray, p: np.ndarray) -> SimpleNamespace:
        """X (T, n_q), theta, windows (the three frame slices and theta), frame and pair
        (H, gradient, value) per window (mapped layout: (n, cols, rows)), y (T-2, rows) and
        Jt (T-2, k3, rows): J^T."""
        x, p = np.array(x, dtype=float), np.array(p, dtype=float)    # copies: x may be casadi's buffer
        key = x.tobytes() + p.tobytes()
        if key == self._key:
            return self._blocks
        st = self._stage
        n_q, T, J = st.body.n_q, st.T, len(st.names)
        X = x[: n_q * T].reshape(T, n_q)          # C order = casadi n_q x T
        theta = x[n_q * T:]
        Y, W = p[: 3 * J * T], p[3 * J * T: 4 * J * T]
        windows = (X[:-2], X[1:-1], X[2:], theta)
        frame = st._frame_h(X, theta, Y, W)
        pair = st._pair_h(X[:-1], X[1:], theta)
        y, Jt = st._dyn_j(*windows)
        self._key = None                            # not valid if an evaluation fails half-way
        self._blocks = SimpleNamespace(X=X, theta=theta, windows=windows, frame=frame, pair=pair, y=y[:, 0], Jt=Jt,
                                       qbar=p[4 * J * T:].reshape(T, n_q))
        self._key = key
        return self._blocks


def value_and_gradient(stage, blocks: SimpleNamespace) -> tuple[float, np.ndarray]:
    """The energy and its gradient (n_x) at the point of ``blocks`` (:meth:`WindowBlocks.at`,
    or :class:`ReverseGradient`'s blocks, which hold gw = J_t^T mu_t instead of Jt)."""
    fns, n_q, T = stage.fns, stage.body.n_q, stage.T
    g = np.zeros((T, n_q))
    g_theta = np.zeros(len(blocks.theta))
    _, g1, e1 = blocks.frame                        # (T, 1, n_q + 8), (T, 1, 1)
    g[:] += g1[:, 0, :n_q]
    g_theta += g1[:, 0, n_q:].sum(axis=0)
    _, g2, e2 = blocks.pair
    g[:-1] += g2[:, 0, :n_q]
    g[1:] += g2[:, 0, n_q:2 * n_q]
    g_theta += g2[:, 0, 2 * n_q:].sum(axis=0)
    d = blocks.X - blocks.qbar
    g += fns.pose_curvature * d
    n_tau = fns.dynamics.size1_out(1)
    mu = multipliers(blocks.y, n_tau, stage._root_curvature)
    gw = blocks.gw(mu) if hasattr(blocks, "gw") else np.einsum("tkr,tr->tk", blocks.Jt, mu)  # J_t^T mu_t
    for a in range(3):
        g[a:T - 2 + a] += gw[:, a * n_q:(a + 1) * n_q]
    g_theta += gw[:, 3 * n_q:].sum(axis=0)
    _, gg, eg = stage._grav_h(blocks.theta)
    g_theta += np.asarray(gg).ravel()
    y = blocks.y
    s = y[:, :n_tau]
    value = (float(e1.sum()) + float(e2.sum()) + 0.5 * float(np.sum(fns.pose_curvature * d * d))
             + 0.5 * float(np.sum((s[1:] - s[:-1]) ** 2))
             + 0.5 * float(np.sum(stage._root_curvature[n_tau:] * y[:, n_tau:] ** 2)) + float(eg))
    return value, np.concatenate([g.ravel(), g_theta])


class ReverseGradient:
    """(energy, gradient) at (x, p) of ``stage`` without the inverse-dynamics Jacobian (the
    Hessian's costliest block, 825 000 instructions per window): the residuals y_t first
    (``dynamics_y``), then mu = Q y, then J_t^T mu_t = (dz/dx_t)^T grad_z(mu_t . y) by one
    reverse sweep per window (``dynamics_vjp`` of :func:`problems.smooth.hessian.window_functions`
    with ``reverse``); the same numbers as :func:`value_and_gradient` of :class:`WindowBlocks`
    to rounding. For stages whose Hessian is not evaluated at every iterate (``hessian_lag``)."""

    def __init__(self, stage, functions: dict):
        from problems.smooth.mapped import Mapped
        n, k = stage.T - 2, stage.threads
        self._stage = stage
        # its own mapped Functions: the stage's (WindowBlocks') buffers hold the blocks it keeps
        self._frame = Mapped(functions["frame"], stage.T, k, shared=(1,))
        self._pair = Mapped(functions["pair"], stage.T - 1, k, shared=(2,))
        self._z = Mapped(functions["dynamics_z"], n, k, shared=(3,))
        self._y = Mapped(functions["dynamics_y"], n, k)
        self._vjp = Mapped(functions["dynamics_vjp"], n, k)

    def __call__(self, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
        st = self._stage
        x, p = np.asarray(x, dtype=float), np.asarray(p, dtype=float)
        n_q, T, J = st.body.n_q, st.T, len(st.names)
        X, theta = x[: n_q * T].reshape(T, n_q), x[n_q * T:]
        Y, W = p[: 3 * J * T], p[3 * J * T: 4 * J * T]
        Z, JzxT = self._z(X[:-2], X[1:-1], X[2:], theta)      # (n, 1, nz), (n, k3, nz): (dz/dx)^T
        z = Z[:, 0]

        def gw(mu: np.ndarray) -> np.ndarray:
            (gz,) = self._vjp(z, np.ascontiguousarray(mu))      # (n, 1, nz)
            return np.einsum("tkz,tz->tk", JzxT, gz[:, 0])

        blocks = SimpleNamespace(X=X, theta=theta, frame=self._frame(X, theta, Y, W), pair=self._pair(X[:-1], X[1:], theta),
                                 y=self._y(z)[0][:, 0], gw=gw, qbar=p[4 * J * T:].reshape(T, n_q))
        return value_and_gradient(st, blocks)
