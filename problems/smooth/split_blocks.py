"""The inverse-dynamics blocks of a smoother window through its contact split (a measured
option, ``Stage(split=True)``): the residual's Jacobian and the second-order part of the
exact Hessian by the chain rule through the closed-form contact forces
(:mod:`problems.smooth.contact_split`: y(z) = S(z, F(w(z)))), instead of differentiating
the whole window residual in z. The same quantities as
:class:`problems.smooth.hessian.Jacobian` and :class:`~problems.smooth.hessian.SecondOrder`
to rounding (``tests/smooth/test_smooth_split.py``).

With S_z, S_F the partial Jacobians of S, F_w of F, w_z of w and D = F_w w_z:

    dy/dz = S_z + S_F D,

and for multipliers mu (the window's mu_t = (Q y)_t), lambda = S_F^T mu, gamma = F_w^T lambda,

    Hess_z(mu . y) = Hess_z(mu . S + gamma . w) + C D + D^T C^T + D^T E D + w_z^T Hess_w(lambda . F) w_z

with C = d^2(mu . S)/dz dF and E = d^2(mu . S)/dF^2 (S and w at fixed F). Every matrix is one
window's; the products are numpy's, batched over the windows. Layouts as
:class:`problems.smooth.mapped.Mapped`'s (a mapped r x c output is (n, c, r)).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from problems.smooth.mapped import Mapped


def split_functions(fns, n_q: int, n_v: int, exact: bool) -> dict[str, ca.Function]:
    """SX Functions of the split's blocks of one window (z = (q, v, vdot, theta)):
    split_w(z) -> w; split_forces(w) -> (F, dF/dw); split_residual(z, F) -> (y, d(y, w)/d(z, F));
    with ``exact`` also split_forces_h(w, lambda) -> Hess_w(lambda . F) and
    split_inner(z, F, mu, gamma) -> Hess_(z, F)(mu . S + gamma . w)."""
    sp = fns.split
    if sp is None:
        raise ValueError("the contact split needs the distributed contact model (ContactConstants.model)")
    th = ca.SX.sym("theta", sp.interface.size1_in(3))
    qz, vz, az = ca.SX.sym("q", n_q), ca.SX.sym("v", n_v), ca.SX.sym("vdot", n_v)
    z = ca.vertcat(qz, vz, az, th)
    F = ca.SX.sym("F", sp.forces.size1_out(0))
    W = ca.SX.sym("w", sp.forces.size1_in(0))
    w, y, Fw = sp.interface(qz, vz, az, th), sp.residual(qz, vz, az, th, F), sp.forces(W)
    # the interface and the residual share their kinematics and inverse dynamics: merged before differentiating
    zF, yw = ca.vertcat(z, F), ca.cse(ca.vertcat(y, w))
    blocks = {"split_w": ca.Function("split_w", [z], [w]),
              "split_forces": ca.Function("split_forces", [W], [Fw, ca.densify(ca.jtimes(Fw, W, ca.DM.eye(W.shape[0])))]),
              "split_residual": ca.Function("split_residual", [z, F], [y, ca.densify(
                  ca.jtimes(yw, zF, ca.DM.eye(zF.shape[0])))])}
    if exact:
        lam, mu, gamma = ca.SX.sym("lam", F.shape[0]), ca.SX.sym("mu", y.shape[0]), ca.SX.sym("gamma", W.shape[0])
        blocks["split_forces_h"] = ca.Function("split_forces_h", [W, lam], [ca.densify(
            ca.hessian(ca.cse(ca.dot(lam, Fw)), W)[0])])
        blocks["split_inner"] = ca.Function("split_inner", [z, F, mu, gamma], [ca.densify(
            ca.hessian(ca.cse(ca.dot(mu, y) + ca.dot(gamma, w)), zF)[0])])
    return blocks


class SplitResidual:
    """Per window: the forces F, F_w^T, and (dy/dz)^T, S_F^T, w_z^T of the split (module
    docstring) from z (n, nz), on ``threads`` threads; the last z's kept (the Jacobian and the
    second-order blocks ask at the same point)."""

    def __init__(self, blocks: dict[str, ca.Function], n: int, threads: int):
        self._w = Mapped(blocks["split_w"], n, threads)
        self._forces = Mapped(blocks["split_forces"], n, threads)
        self._residual = Mapped(blocks["split_residual"], n, threads)
        self.nz = blocks["split_w"].size1_in(0)
        self.rows = blocks["split_residual"].size1_out(0)
        self._out: np.ndarray | None = None
        self._key: bytes | None = None
        self._last: tuple | None = None

    def __call__(self, Z: np.ndarray):
        """(y (n, rows), JzT (n, nz, rows) = (dy/dz)^T, w (n, nw), F (n, nF), FwT (n, nw, nF),
        SFT (n, nF, rows), wzT (n, nz, nw)); the arrays are the mapped Functions' buffers (valid until the next call)."""
        Z = np.ascontiguousarray(Z, dtype=float)
        if Z.tobytes() == self._key:
            return self._last
        self._key = None                                              # not valid if an evaluation fails half-way
        nz, rows = self.nz, self.rows
        (w,) = self._w(Z)
        F, FwT = self._forces(np.ascontiguousarray(w[:, 0]))
        y, JT = self._residual(Z, np.ascontiguousarray(F[:, 0]))      # (n, nz + nF, rows + nw)
        SzT, SFT, wzT = JT[:, :nz, :rows], JT[:, nz:, :rows], JT[:, :nz, rows:]
        if self._out is None:
            self._out = np.empty(SzT.shape)
        DT = np.matmul(wzT, FwT)                                      # (n, nz, nF): D^T
        np.matmul(DT, SFT, out=self._out)
        self._out += SzT
        self._last, self._key = (y[:, 0], self._out, w[:, 0], F[:, 0], FwT, SFT, wzT), Z.tobytes()
        return self._last


class SplitJacobian:
    """:class:`problems.smooth.hessian.Jacobian` through the split: (q0s, q1s, q2s, theta) ->
    [y (n, 1, rows), J^T (n, k3, rows)]."""

    def __init__(self, blocks: dict[str, ca.Function], n: int, threads: int):
        self._z = Mapped(blocks["dynamics_z"], n, threads, shared=(3,))
        self.residual = SplitResidual(blocks, n, threads)
        self._out: np.ndarray | None = None

    def __call__(self, q0, q1, q2, theta) -> list[np.ndarray]:
        Z, JzxT = self._z(q0, q1, q2, theta)                # (n, 1, nz), (n, k3, nz): (dz/dx)^T
        y, JzT, *_ = self.residual(Z[:, 0])
        if self._out is None:
            self._out = np.empty((JzxT.shape[0], JzxT.shape[1], JzT.shape[2]))
        return [y[:, None, :], np.matmul(JzxT, JzT, out=self._out)]


class SplitSecondOrder:
    """:class:`problems.smooth.hessian.SecondOrder` through the split: (q0s, q1s, q2s, theta,
    mu) -> [Hess_x(mu_t . y_t) (n, k3, k3)], with Hess_z(mu . y) of the module docstring and
    the same chain rule in x (Jz^T Hess_z Jz + Hess_x(g . Z), g = (dy/dz)^T mu); ``residual``: a
    :class:`SplitResidual` to share (the Jacobian's: its last point kept), None: its own."""

    def __init__(self, blocks: dict[str, ca.Function], n: int, threads: int, residual: SplitResidual | None = None):
        self._z = Mapped(blocks["dynamics_z"], n, threads, shared=(3,))
        self._split = residual if residual is not None else SplitResidual(blocks, n, threads)
        self._forces_h = Mapped(blocks["split_forces_h"], n, threads)
        self._inner = Mapped(blocks["split_inner"], n, threads)
        self._chain = Mapped(blocks["dynamics_chain"], n, threads, shared=(3,))

    def __call__(self, q0, q1, q2, theta, mu) -> list[np.ndarray]:
        mu = np.ascontiguousarray(mu, dtype=float)
        Z, JzxT = self._z(q0, q1, q2, theta)
        Z = np.ascontiguousarray(Z[:, 0])
        _, JzT, w, F, FwT, SFT, wzT = self._split(Z)
        nz = JzT.shape[1]
        gz = np.einsum("tzr,tr->tz", JzT, mu)                         # grad_z(mu . y)
        lam = np.einsum("tfr,tr->tf", SFT, mu)
        gamma = np.einsum("twf,tf->tw", FwT, lam)
        (Hw,) = self._forces_h(np.ascontiguousarray(w), lam)         # (n, nw, nw)
        (H,) = self._inner(Z, np.ascontiguousarray(F), mu, gamma)    # (n, nz + nF, nz + nF) symmetric
        DT = np.matmul(wzT, FwT)                                      # (n, nz, nF)
        P = np.matmul(H[:, :nz, nz:], DT.transpose(0, 2, 1))          # C D
        Hz = H[:, :nz, :nz] + P + P.transpose(0, 2, 1)
        Hz += np.matmul(np.matmul(DT, H[:, nz:, nz:]), DT.transpose(0, 2, 1))
        Hz += np.matmul(np.matmul(wzT, Hw), wzT.transpose(0, 2, 1))
        (K,) = self._chain(q0, q1, q2, theta, gz)                     # (n, k3, k3) symmetric
        return [np.matmul(np.matmul(JzxT, Hz), JzxT.transpose(0, 2, 1)) + K]
