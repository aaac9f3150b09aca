"""The exact, sparse Hessian of the smoothing energy, assembled from per-window blocks.

Letting casadi differentiate the mapped energy twice (``nlpsol``'s own Hessian) colours
the whole banded Hessian and sweeps every colour through the whole graph: 11 s per
evaluation for 40 frames. Here the same matrix is built window by window:

* one frame (q_t, theta) and two frames (q_t, q_t+1, theta): dense SX Hessians;
* three frames, the inverse dynamics: with y_t = (tau_t / (m sigma_dtau), r_f / m,
  r_tau / m) the energy there is E_root + E_smooth = 1/2 y^T Q y for a constant banded Q
  (diagonal for the root wrench; the second-difference matrix D^T D over consecutive
  frames for the torques), so exactly

      H = sum_t J_t^T Q_tt J_t + sum_t (J_t^T Q_t,t+1 J_t+1 + transpose) + sum_t Hess(mu_t . y_t)

  with J_t = dy_t/dx_t and mu_t = (Q y)_t. The last term, the only one that needs second
  derivatives of the inverse dynamics, is computed through (q_t, v_t, vdot_t, theta),
  where the dynamics are linear in vdot (chain rule with the velocity differences);
* the gravity term: 8 x 8.

The blocks are evaluated by mapped SX Functions and summed into the upper triangle of the
global Hessian (:class:`HessianAssembly`) with precomputed nonzero positions.
Unknowns x = (q_0, ..., q_{T-1}, theta), frame-major, theta last.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from problems.smooth.energy import THETA_NAMES, EnergyFunctions

N_THETA = len(THETA_NAMES)


def window_functions(fns: EnergyFunctions, n_q: int, n_v: int, n_joints: int) -> dict[str, ca.Function]:
    """SX Functions of the Hessian blocks of one window (module docstring)."""
    th = ca.SX.sym("theta", N_THETA)
    q = [ca.SX.sym(f"q{i}", n_q) for i in range(3)]
    y, w = ca.SX.sym("y", 3, n_joints), ca.SX.sym("w", n_joints)
    x1 = ca.vertcat(q[0], th)
    e1 = sum(fns.frame(q[0], th, y, w))
    frame = ca.Function("frame_hessian", [q[0], th, y, w], [ca.hessian(e1, x1)[0]])
    x2 = ca.vertcat(q[0], q[1], th)
    pair = ca.Function("pair_hessian", [q[0], q[1], th], [ca.hessian(fns.pair(q[0], q[1], th), x2)[0]])
    gravity = ca.Function("gravity_hessian", [th], [ca.hessian(fns.gravity(th), th)[0]])

    # inverse dynamics through z = (q_t, v_t, vdot_t, theta)
    qz, vz, az = ca.SX.sym("q", n_q), ca.SX.sym("v", n_v), ca.SX.sym("vdot", n_v)
    z = ca.vertcat(qz, vz, az, th)
    _, tau_s, _, rf, rt, _ = fns.inverse(qz, vz, az, th)
    mass = fns.mass
    yz = ca.vertcat(tau_s, rf / mass, rt / mass)
    mu = ca.SX.sym("mu", yz.shape[0])
    lin = ca.dot(mu, yz)
    inner = ca.Function("inner", [z, mu], [yz, ca.jacobian(yz, z), ca.hessian(lin, z)[0], ca.gradient(lin, z)])
    x3 = ca.vertcat(q[0], q[1], q[2], th)
    v0 = fns.velocity(q[0], q[1], fns.dt)
    v1 = fns.velocity(q[1], q[2], fns.dt)
    Z = ca.vertcat(q[0], v0, (v1 - v0) / fns.dt, th)
    Jzx = ca.jacobian(Z, x3)
    mu_z = ca.SX.sym("mu_z", Z.shape[0])
    K = ca.Function("chain", [x3, mu_z], [ca.hessian(ca.dot(mu_z, Z), x3)[0]])
    y3, Jyz, Hz, gz = inner(Z, mu)
    H3 = ca.mtimes([Jzx.T, Hz, Jzx]) + K(x3, gz)
    dynamics = ca.Function("dynamics_hessian", [q[0], q[1], q[2], th, mu],
                           [y3, ca.densify(ca.mtimes(Jyz, Jzx)), ca.densify(H3)])
    outputs = ca.Function("dynamics_outputs", [q[0], q[1], q[2], th], [y3])
    y_x = ca.vertcat(*fns.dynamics(q[0], q[1], q[2], th)[1:2], *[v / mass for v in fns.dynamics(q[0], q[1], q[2], th)[3:5]])
    jacobian = ca.Function("dynamics_jacobian", [q[0], q[1], q[2], th], [y_x, ca.densify(ca.jacobian(y_x, x3))])
    return {"frame": frame, "pair": pair, "gravity": gravity, "dynamics": dynamics, "outputs": outputs,
            "jacobian": jacobian}


def _block_index(starts: np.ndarray, width: int, n_frames_total: int, n_q: int) -> np.ndarray:
    """(W, width * n_q + N_THETA) global indices of windows starting at frames ``starts``."""
    theta0 = n_frames_total * n_q
    local = np.arange(width * n_q)
    idx = starts[:, None] * n_q + local[None, :]
    return np.concatenate([idx, np.broadcast_to(theta0 + np.arange(N_THETA), (len(starts), N_THETA))], axis=1)


class HessianAssembly:
    """Upper-triangular sparsity of the Hessian of T frames and the maps from each block
    entry to its nonzero, so that a Hessian is ``np.bincount`` of the block values.

    The pattern is the band of frames at most ``BAND`` = 3 apart (the torque differences
    couple windows t and t+1, frames t .. t+3), dense rows and columns for theta. Column c
    of frame f holds the rows of frames max(0, f - 3) .. f (of frame f only those <= c),
    a theta column every row above it, so a nonzero's position follows from (row, col)."""

    BAND = 3

    def __init__(self, n_frames: int, n_q: int):
        T, B = n_frames, self.BAND
        self.n_q, self.T = n_q, T
        self.n = T * n_q + N_THETA
        cols = np.arange(self.n)
        fc, lc = np.divmod(np.minimum(cols, T * n_q - 1), n_q)
        first = np.maximum(0, fc - B)
        counts = np.where(cols < T * n_q, n_q * (fc - first) + lc + 1, cols + 1)
        self.colptr = np.concatenate([[0], np.cumsum(counts)])
        self.nnz = int(self.colptr[-1])
        starts = np.where(cols < T * n_q, first * n_q, 0)
        rows = np.repeat(starts - self.colptr[:-1], counts) + np.arange(self.nnz)
        self.sparsity = ca.Sparsity(self.n, self.n, self.colptr.tolist(), rows.tolist())
        self.index = {
            "frame": _block_index(np.arange(T), 1, T, n_q),
            "pair": _block_index(np.arange(T - 1), 2, T, n_q),
            "dynamics": _block_index(np.arange(T - 2), 3, T, n_q),
        }
        self.position, self.factor = {}, {}
        for name, idx in self.index.items():
            r, c = idx[:, :, None], idx[:, None, :]
            self.position[name] = self._position(np.minimum(r, c), np.maximum(r, c)).ravel()
            self.factor[name] = np.broadcast_to(r <= c, (idx.shape[0], idx.shape[1], idx.shape[1])).astype(float).ravel()
        dyn = self.index["dynamics"]
        r, c = dyn[:-1, :, None], dyn[1:, None, :]
        self.position["cross"] = self._position(np.minimum(r, c), np.maximum(r, c)).ravel()
        # C + C^T: an off-diagonal entry lands once in the upper triangle, a diagonal one twice
        self.factor["cross"] = np.where(r == c, 2.0, 1.0).ravel()
        th = np.arange(T * n_q, self.n)
        r, c = np.broadcast_to(th[:, None], (N_THETA, N_THETA)), np.broadcast_to(th[None, :], (N_THETA, N_THETA))
        self.position["gravity"] = self._position(np.minimum(r, c), np.maximum(r, c)).ravel()
        self.factor["gravity"] = (r <= c).astype(float).ravel()

    def _position(self, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Nonzero index of upper-triangular entries (r <= c)."""
        n_q, T = self.n_q, self.T
        q_col = c < T * n_q
        fc = np.where(q_col, c // n_q, 0)
        offset = np.where(q_col, r - np.maximum(0, fc - self.BAND) * n_q, r)
        return self.colptr[c] + offset

    def assemble(self, blocks: dict[str, np.ndarray]) -> np.ndarray:
        """Nonzeros (CSC order of ``sparsity``) of the sum of ``blocks`` (name -> (W, k, k))."""
        out = np.zeros(self.nnz)
        for name, values in blocks.items():
            out += np.bincount(self.position[name], weights=self.factor[name] * np.ravel(values),
                               minlength=self.nnz)
        return out
