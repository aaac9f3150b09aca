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
  where the dynamics are linear in vdot (chain rule with the velocity differences); the
  Gauss-Newton Hessian leaves it out and needs only J_t, also through z (dy/dz dz/dx);
* the gravity term: 8 x 8.

Each expression is reduced by common-subexpression elimination (``ca.cse``) before it is
differentiated: the inverse dynamics' 34 500 SX operations become 17 000, and their
Jacobian (by forward mode) 460 000 instead of 840 000 (2 times faster to evaluate, same
numbers to rounding; counted as instructions with the foot terms: 926 000 in x, 825 000
through z, the exact inner Hessian 4.5 instead of 12.0 million). The blocks are evaluated
by mapped SX Functions (over ``threads`` threads) and summed into
the upper triangle of the global Hessian by :class:`HessianAssembly`: each block is added
by a few slice additions into a banded store (one n_q x n_q block per frame pair at most
3 frames apart, one n_q x 8 block per frame for theta) and the store is gathered into the
nonzeros by one precomputed index, so that assembly costs O(T) time and memory.
Unknowns x = (q_0, ..., q_{T-1}, theta), frame-major, theta last.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from problems.smooth.energy import THETA_NAMES, EnergyFunctions
from problems.smooth.split_blocks import split_functions

N_THETA = len(THETA_NAMES)


def window_functions(fns: EnergyFunctions, n_q: int, n_v: int, n_joints: int,
                     exact: bool = True, reverse: bool = False, split: bool = False) -> dict[str, ca.Function]:
    """SX Functions of the Hessian blocks of one window (module docstring):

    frame(q, theta, y, w) -> (H (n_q + 8 square), gradient, value); pair(q0, q1, theta) ->
    (H (2 n_q + 8), gradient, value); gravity(theta) -> (H (8 x 8), gradient, value);
    dynamics_z(q0, q1, q2, theta) -> (z, dz/dx) and jacobian_z(z) -> (y, dy/dz) of the stacked
    inverse-dynamics residual, which :class:`Jacobian` composes; with ``exact`` also the
    blocks of Hess(mu . y) that :class:`SecondOrder` composes (the costliest by far: built
    only when asked for): dynamics_inner(z, mu) -> (Hess_z(mu . y), grad_z(mu . y)),
    dynamics_chain(q0, q1, q2, theta, g) -> Hess_x(g . z); with ``reverse`` the gradient's
    blocks without the Jacobian (:class:`problems.smooth.blocks.ReverseGradient`):
    dynamics_y(z) -> y and dynamics_vjp(z, mu) -> grad_z(mu . y) by reverse mode; with ``split``
    the blocks of :func:`problems.smooth.split_blocks.split_functions` (the inverse dynamics
    through its contact forces), and with ``exact`` not dynamics_inner, which they replace."""
    th = ca.SX.sym("theta", N_THETA)
    q = [ca.SX.sym(f"q{i}", n_q) for i in range(3)]
    y, w = ca.SX.sym("y", 3, n_joints), ca.SX.sym("w", n_joints)
    x1 = ca.vertcat(q[0], th)
    e1 = ca.cse(sum(fns.frame(q[0], th, y, w)))
    h1, g1 = ca.hessian(e1, x1)
    frame = ca.Function("frame_hessian", [q[0], th, y, w], [ca.densify(h1), ca.densify(g1), e1])
    x2 = ca.vertcat(q[0], q[1], th)
    e2 = ca.cse(fns.pair(q[0], q[1], th))
    h2, g2 = ca.hessian(e2, x2)
    pair = ca.Function("pair_hessian", [q[0], q[1], th], [ca.densify(h2), ca.densify(g2), e2])
    hg, gg = ca.hessian(fns.gravity(th), th)
    gravity = ca.Function("gravity_hessian", [th], [ca.densify(hg), ca.densify(gg), fns.gravity(th)])
    mass = fns.mass
    x3 = ca.vertcat(q[0], q[1], q[2], th)
    # the inverse dynamics through z = (q_t, v_t, vdot_t, theta): y = y(z(x)), dy/dx = dy/dz dz/dx
    # (forward mode in z, one direction per element: 825 000 instructions against 926 000 in x,
    # 11 % faster; the product dy/dz dz/dx by numpy: :class:`Jacobian`)
    qz, vz, az = ca.SX.sym("q", n_q), ca.SX.sym("v", n_v), ca.SX.sym("vdot", n_v)
    z = ca.vertcat(qz, vz, az, th)
    _, tau_s, _, rf, rt, _ = fns.inverse(qz, vz, az, th)
    # the load-weighted foot residuals (problems.smooth.foot_terms) join the stacked residual
    yz = ca.vertcat(tau_s, rf / mass, rt / mass, *([fns.foot_inverse(qz, vz, az, th)] if fns.foot is not None else []))
    y_c = ca.cse(yz)
    v0 = fns.velocity(q[0], q[1], fns.dt)
    v1 = fns.velocity(q[1], q[2], fns.dt)
    Z = ca.vertcat(q[0], v0, (v1 - v0) / fns.dt, th)
    blocks = {"frame": frame, "pair": pair, "gravity": gravity,
              "dynamics_z": ca.Function("dynamics_z", [q[0], q[1], q[2], th], [Z, ca.densify(ca.jacobian(Z, x3))])}
    if split:
        blocks.update(split_functions(fns, n_q, n_v, exact))
    else:
        blocks["jacobian_z"] = ca.Function("dynamics_jacobian_z", [z], [y_c, ca.densify(
            ca.jtimes(y_c, z, ca.DM.eye(z.shape[0])))])
    if not (exact or reverse):
        return blocks
    mu = ca.SX.sym("mu", yz.shape[0])
    # reduced before it is differentiated: 4.5 million instructions per window against 12.0
    # million for the inner Hessian, 32 against 82 ms per window (20 windows), same to 9e-15
    lin = ca.cse(ca.dot(mu, yz))
    if reverse:
        blocks["dynamics_y"] = ca.Function("dynamics_y", [z], [y_c])
        blocks["dynamics_vjp"] = ca.Function("dynamics_vjp", [z, mu], [ca.densify(ca.gradient(lin, z))])
    if not exact:
        return blocks
    if not split:
        blocks["dynamics_inner"] = ca.Function("dynamics_inner", [z, mu],
                                               [ca.densify(ca.hessian(lin, z)[0]), ca.densify(ca.gradient(lin, z))])
    mu_z = ca.SX.sym("mu_z", Z.shape[0])
    blocks["dynamics_chain"] = ca.Function("dynamics_chain", [q[0], q[1], q[2], th, mu_z],
                                           [ca.densify(ca.hessian(ca.dot(mu_z, Z), x3)[0])])
    return blocks


class Jacobian:
    """(y_t, J_t^T) of every window t of ``n``: the stacked inverse-dynamics residual and its
    Jacobian in x_t = (q_t, q_t+1, q_t+2, theta), J_t = dy/dz dz/dx_t (:func:`window_functions`'
    dynamics_z and jacobian_z), on ``threads`` threads; called as a mapped Function would be:
    (q0s, q1s, q2s, theta) -> [y (n, 1, rows), J^T (n, k3, rows)]."""

    def __init__(self, blocks: dict[str, ca.Function], n: int, threads: int):
        from problems.smooth.mapped import Mapped
        self._z = Mapped(blocks["dynamics_z"], n, threads, shared=(3,))
        self._y = Mapped(blocks["jacobian_z"], n, threads)
        self._out = None

    def __call__(self, q0, q1, q2, theta) -> list[np.ndarray]:
        Z, JzxT = self._z(q0, q1, q2, theta)                # (n, 1, nz), (n, k3, nz): (dz/dx)^T
        y, JzT = self._y(Z[:, 0])                           # (n, 1, rows), (n, nz, rows): (dy/dz)^T
        if self._out is None:
            self._out = np.empty((JzxT.shape[0], JzxT.shape[1], JzT.shape[2]))
        return [y, np.matmul(JzxT, JzT, out=self._out)]


class SecondOrder:
    """Hess(mu_t . y_t) of every window t of ``n`` (the exact Hessian's part that
    Gauss-Newton leaves out) from :func:`window_functions`' dynamics blocks, on ``threads``
    threads: with z_t = Z(x_t) = (q_t, v_t, vdot_t, theta) and g_t = d(mu_t . y)/dz,

        Hess_x(mu_t . y_t) = Jz_t^T Hess_z(mu_t . y) Jz_t + Hess_x(g_t . Z),

    the outer products by numpy, not in the SX graph: the same block composed in SX had
    12.3 million instructions per window and all the blocks took 15 s CPU to build, now 8 s
    or less (the inner Hessian of the reduced mu . y: 4.5 million instructions, 32 ms per
    window where the composed block took 85-110). Called as the mapped Function it replaces:
    (q0s, q1s, q2s, theta, mu) -> [(n, k3, k3)]."""

    def __init__(self, blocks: dict[str, ca.Function], n: int, threads: int):
        from problems.smooth.mapped import Mapped
        self._z = Mapped(blocks["dynamics_z"], n, threads, shared=(3,))
        self._inner = Mapped(blocks["dynamics_inner"], n, threads)
        self._chain = Mapped(blocks["dynamics_chain"], n, threads, shared=(3,))

    def __call__(self, q0, q1, q2, theta, mu) -> list[np.ndarray]:
        Z, JzT = self._z(q0, q1, q2, theta)                 # (n, 1, nz), (n, k3, nz): Jz^T
        Hz, gz = self._inner(Z[:, 0], mu)                   # (n, nz, nz) symmetric, (n, 1, nz)
        (K,) = self._chain(q0, q1, q2, theta, gz[:, 0])     # (n, k3, k3) symmetric
        return [np.matmul(np.matmul(JzT, Hz), JzT.transpose(0, 2, 1)) + K]


class HessianAssembly:
    """Upper-triangular sparsity of the Hessian of T frames and its assembly from blocks.

    The pattern is the band of frames at most ``BAND`` = 3 apart (the torque differences
    couple windows t and t+1, frames t .. t+3), dense rows and columns for theta. Column c
    of frame f holds the rows of frames max(0, f - 3) .. f (of frame f only those <= c),
    a theta column every row above it.

    The store: ``band`` (T, BAND + 1, n_q, n_q), band[f, d] the block of rows of frame
    f - d and columns of frame f; ``side`` (T, n_q, 8) rows of frame f, theta columns;
    ``corner`` (8, 8). ``gather`` maps the nonzeros (CSC order of ``sparsity``) to the
    flattened store (band, side, corner)."""

    BAND = 3

    def __init__(self, n_frames: int, n_q: int):
        T, B, n = n_frames, self.BAND, n_q
        if T < 4:
            raise ValueError(f"need at least 4 frames, got {T}")
        self.n_q, self.T = n, T
        self.n = T * n + N_THETA
        cols = np.arange(self.n)
        fc, lc = np.divmod(np.minimum(cols, T * n - 1), n)
        first = np.maximum(0, fc - B)
        q_col = cols < T * n
        counts = np.where(q_col, n * (fc - first) + lc + 1, cols + 1)
        self.colptr = np.concatenate([[0], np.cumsum(counts)])
        self.nnz = int(self.colptr[-1])
        starts = np.where(q_col, first * n, 0)
        rows = np.repeat(starts - self.colptr[:-1], counts) + np.arange(self.nnz)
        self.sparsity = ca.Sparsity(self.n, self.n, self.colptr.tolist(), rows.tolist())
        col = np.repeat(cols, counts)
        self.gather = self._store_index(rows, col)
        self._flat: np.ndarray | None = None

    def _store_index(self, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Flat index in the store of upper-triangular entries (r <= c)."""
        n, T, B = self.n_q, self.T, self.BAND
        n_band = T * (B + 1) * n * n
        fr, lr = np.divmod(r, n)
        fc, lc = np.divmod(c, n)
        band = ((fc * (B + 1) + (fc - fr)) * n + lr) * n + lc
        k = c - T * n
        side = n_band + (fr * n + lr) * N_THETA + k
        corner = n_band + T * n * N_THETA + (r - T * n) * N_THETA + k
        out = np.where(c < T * n, band, np.where(r < T * n, side, corner))
        return out.astype(np.int64)

    def store(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The store (band, side, corner), zeroed: views of one flat array that this
        assembly keeps and reuses (a fresh 20-50 MB per Hessian costs page faults), so a
        store is valid until the next call."""
        n, T = self.n_q, self.T
        if self._flat is None:
            self._flat = np.zeros(T * (self.BAND + 1) * n * n + T * n * N_THETA + N_THETA * N_THETA)
        else:
            self._flat.fill(0.0)
        a, b = T * (self.BAND + 1) * n * n, T * n * N_THETA
        return (self._flat[:a].reshape(T, self.BAND + 1, n, n), self._flat[a:a + b].reshape(T, n, N_THETA),
                self._flat[a + b:].reshape(N_THETA, N_THETA))

    def add_windows(self, store, values: np.ndarray, width: int, start: int = 0) -> None:
        """Add the symmetric blocks ``values`` (W, width n_q + 8, same) of the windows of
        ``width`` frames starting at frames start .. start + W - 1."""
        band, side, corner = store
        n, W, s = self.n_q, values.shape[0], int(start)
        for a in range(width):
            ra = slice(a * n, (a + 1) * n)
            for b in range(a, width):
                band[s + b:s + b + W, b - a] += values[:, ra, b * n:(b + 1) * n]
            side[s + a:s + a + W] += values[:, ra, width * n:]
        corner += values[:, width * n:, width * n:].sum(axis=0)

    def add_cross(self, store, values: np.ndarray, width: int, start: int = 0) -> None:
        """Add C_t + C_t^T for the blocks ``values`` (W, width n_q + 8, same) with rows of
        the window of frames t .. t+width-1 (and theta) and columns of the window starting
        one frame later, t = start .. start + W - 1."""
        band, side, corner = store
        n, W, s = self.n_q, values.shape[0], int(start)
        th = slice(width * n, None)
        for a in range(width):
            ra = slice(a * n, (a + 1) * n)
            for b in range(width):
                block = values[:, ra, b * n:(b + 1) * n]          # rows frame t+a, columns t+1+b
                d = 1 + b - a
                if d > 0:
                    band[s + 1 + b:s + 1 + b + W, d] += block
                elif d == 0:
                    band[s + a:s + a + W, 0] += block + block.transpose(0, 2, 1)
                else:
                    band[s + a:s + a + W, -d] += block.transpose(0, 2, 1)
            side[s + a:s + a + W] += values[:, ra, th]
            side[s + 1 + a:s + 1 + a + W] += values[:, th, ra].transpose(0, 2, 1)
        c = values[:, th, th].sum(axis=0)
        corner += c + c.T

    def nonzeros(self) -> np.ndarray:
        """Nonzeros (CSC order of ``sparsity``) of the upper triangle assembled in the
        store of the last :meth:`store` call."""
        if self._flat is None:
            raise RuntimeError("nothing assembled: call store() and add blocks first")
        return self._flat[self.gather]
