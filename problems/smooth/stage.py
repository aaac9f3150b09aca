"""One stage of the smoother: the whole-sequence NLP at one frame rate, solved by IPOPT
with the exact gradient and the sparse Hessian (Gauss-Newton in E_root and E_smooth by
default, or exact) of :mod:`problems.smooth.hessian` (blocks by :class:`Mapped` on
``threads`` threads; both through the callbacks of :mod:`problems.smooth.newton`).

Unknowns x = (q_0, ..., q_{T-1}, theta) (frame-major, theta last); parameters
p = (vec Y, vec W, vec QBAR): the observations (3J per frame, joint-major), their weights
(J per frame, 0 where missing) and the pose prior's poses (n_q per frame).

Convergence. IPOPT's first-order test (tol 1e-8 on the gradient) cannot be met here: the
Hessian's eigenvalues span 1e2 to 5e13 (1.5 s of the walk at 30 Hz), so rounding alone
leaves gradients of 1e-3 and more at the optimum. A stage has converged when the exact
Newton decrement certifies a local minimum (:meth:`Stage.remaining_decrease` with
``model="exact"``): the exact Hessian positive definite over the unknowns off their bounds
(the second-order sufficient condition, by the signs of an unpivoted LDL^T) and
g^T H^-1 g / 2, the decrease its quadratic model still promises, at most ``tolerance``
relative to the energy (status ``CONVERGED``, stage_monitor). Not the Gauss-Newton
decrement: it leaves out the second derivatives of the contact allocation (steep over a
few mm), and at the 60 Hz stage of deepmimic_walk-global's first second (83ca429; its
decrement 1.27, tol 0.40) the energy curved 9x more along the step than that model says,
the exact Hessian had 9 negative eigenvalues and 10 exact-Hessian iterations lowered E by 1.9.

The solve: IPOPT with the Gauss-Newton Hessian (a 16th of the exact one's cost at 61
frames) until the monitor finds the Gauss-Newton decrement within the tolerance or IPOPT
stops; there the certificate is checked. With ``polish`` ("projected" or "exact"), an
uncertified stage is continued from there by a second IPOPT run with that Hessian (at
most ``polish_iterations``; ``newton``: :mod:`problems.smooth.polish`'s modified Newton
steps instead), checked by the certificate at every iterate. ``projected``:
the exact Hessian with each window's second-order block of the inverse dynamics projected
onto its positive eigenvalues (PSD like Gauss-Newton, at least as curved as exact).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp

from dynamics.body3d import Body3D
from problems.smooth.energy import TERM_NAMES, build_energy, sequence_energy
from problems.smooth.hessian import N_THETA, HessianAssembly, Jacobian, SecondOrder, window_functions
from problems.smooth.blocks import ReverseGradient, WindowBlocks, multipliers, value_and_gradient
from problems.smooth.mapped import Mapped
from problems.smooth.polish import polish as newton_polish
from problems.smooth.split_blocks import SplitJacobian, SplitSecondOrder
from problems.smooth.newton import GradientCallback, HessianCallback, newton_decrement, positive_part
from problems.smooth.stage_monitor import CONVERGED, CONVERGED_GN, HANDOVER, StageMonitor, recorded_interrupts
from problems.smooth.weights import ContactConstants, Weights

HESSIANS = ("gauss-newton", "exact", "projected")
"""``exact``: the exact Hessian; ``gauss-newton``: the same without the second derivatives
of the inverse dynamics in E_root and E_smooth (their J^T Q J part only; every other term
exact), positive semidefinite there and far cheaper."""
POLISHES = ("exact", "projected", "newton")
"""A stage's second phase: IPOPT with that Hessian, or ``newton``: :mod:`problems.smooth.polish`
(the exact Hessian with its negative pivots flipped, backtracked on the energy)."""
CHUNK = 32
"""Windows whose inverse-dynamics blocks are multiplied and added at a time (cache-sized)."""
CERTIFY_WITHIN = 10.0
"""The certificate (an exact Hessian) is evaluated at a stage's end where the Gauss-Newton
decrement is within this many tolerances (measured: 0.29 / 1.27 Gauss-Newton against 0.31 /
inf exact on the 1 s walk's 30 / 60 Hz stages); further out the stage is reported not
converged with its Gauss-Newton decrement, without building the exact blocks."""
POLISH_ITERATIONS = 40
"""IPOPT iterations of the second phase (``polish``) of a stage that the first did not certify."""
THREADS = min(2, os.cpu_count() or 1)
"""Threads the Hessian blocks are evaluated on by default (the results do not depend on it)."""
HINGE_FLEX_BOUNDS = (math.radians(-20.0), math.radians(170.0))
"""Elbow and knee flexion range (rad), as the kinematic fit: no mirrored limbs."""


@dataclass(frozen=True)
class StageSolution:
    """The optimum of one stage: poses (T, n_q), theta (8), each energy term, IPOPT's
    verdict, whether it counts as converged (``success``) and ``remaining``, the decrease
    of the energy the quadratic model named by ``decrement`` ("exact": the certificate, or
    "gauss-newton") still predicts there (:meth:`Stage.remaining_decrease`)."""

    q: np.ndarray
    theta: np.ndarray
    energy: dict[str, float]
    success: bool
    status: str
    iterations: int
    wall_time: float
    remaining: float
    decrement: str = "exact"


class Stage:
    """The NLP of one stage (module docstring)."""

    def __init__(self, body: Body3D, names: tuple[str, ...], up: np.ndarray, n_frames: int, rate_hz: float,
                 weights: Weights, root_relative: bool = False, contact: ContactConstants = ContactConstants(),
                 contact_segments: tuple[str, ...] | None = None, max_iterations: int = 200,
                 tolerance: float = 1e-4, print_level: int = 0, hessian: str = "gauss-newton",
                 ipopt: dict | None = None, threads: int = THREADS,
                 tilt_prior: tuple[float, float] | None = None, certify: bool = True,
                 polish: str | None = None, polish_iterations: int = POLISH_ITERATIONS, hessian_lag: int = 1,
                 split: bool = False):
        T = int(n_frames)
        if hessian not in HESSIANS:
            raise ValueError(f"hessian must be one of {HESSIANS}, got {hessian!r}")
        if polish is not None and (polish not in POLISHES or not certify):
            raise ValueError(f"polish must be None or one of {POLISHES} (with certify), got {polish!r}")
        self.hessian, self.certify, self.polish, self.tolerance = hessian, bool(certify), polish, float(tolerance)
        if T < 4:
            raise ValueError(f"a stage needs at least 4 frames, got {T}")
        self.body, self.names, self.T, self.rate_hz = body, tuple(names), T, float(rate_hz)
        self.up = np.asarray(up, float) / np.linalg.norm(up)
        n_q, J = body.n_q, len(names)
        self.n_x, self.n_p = T * n_q + N_THETA, 4 * J * T + n_q * T
        self.fns = build_energy(body, self.names, self.up, rate_hz, weights, root_relative, contact, contact_segments,
                                tilt_prior, split)
        self.weights = w8 = weights.at_rate(rate_hz)
        self._root_curvature = np.concatenate([np.zeros(self.fns.dynamics.size1_out(1)),
                                               np.full(3, 1 / w8.sigma_rf**2), np.full(3, 1 / w8.sigma_rtau**2),
                                               # foot residuals (problems.smooth.foot_terms): weight 1
                                               np.ones(0 if self.fns.foot is None else self.fns.foot.size1_out(0))])
        # the exact blocks (8 s CPU) now for an exact or projected IPOPT Hessian, else at the first certificate
        exact_blocks = hessian != "gauss-newton"
        # hessian_lag k > 1 (measured, not faster: bench.smooth_levers): IPOPT's Hessian at every k-th iterate only
        # (newton.HessianCallback), the gradient then without the Jacobian (blocks.ReverseGradient)
        # split (measured option): the inverse dynamics' blocks through its contact forces (split_blocks)
        self.split, self.threads = bool(split), int(threads)
        blocks = window_functions(self.fns, n_q, body.n_v, J, exact=exact_blocks, reverse=hessian_lag > 1, split=split)
        self._frame_h = Mapped(blocks["frame"], T, self.threads, shared=(1,))
        self._pair_h = Mapped(blocks["pair"], T - 1, self.threads, shared=(2,))
        self._dyn_j = (SplitJacobian if split else Jacobian)(blocks, T - 2, self.threads)
        if exact_blocks:
            self._dyn_h = (SplitSecondOrder(blocks, T - 2, self.threads, self._dyn_j.residual) if split else
                           SecondOrder(blocks, T - 2, self.threads))
        self._inner: tuple[bytes, np.ndarray] | None = None   # the last (x, p) key and its second-order blocks
        self._last_h: tuple[tuple[str, bytes], np.ndarray] | None = None   # the last Hessian's (mode, key) and nonzeros
        self._grav_h = blocks["gravity"]
        self.assembly = HessianAssembly(T, n_q)
        k3 = 3 * n_q + N_THETA
        self._work = {"dynamics": np.empty((min(CHUNK, T - 2), k3, k3)), "cross": np.empty((min(CHUNK, T - 3), k3, k3))}

        x, p = ca.MX.sym("x", self.n_x), ca.MX.sym("p", self.n_p)
        terms = sequence_energy(self.fns, *self._split(x, p))
        self._terms = ca.Function("terms", [x, p], [terms[k] for k in TERM_NAMES])
        f = sum(terms.values())
        self._hessian = HessianCallback(self, hessian, hessian_lag)
        self._blocks = WindowBlocks(self)
        self._gradient = GradientCallback(ReverseGradient(self, blocks) if hessian_lag > 1 else
                                          lambda x, p: value_and_gradient(self, self._blocks.at(x, p)), self.n_x, self.n_p)
        self._monitor = StageMonitor(self)
        # IPOPT's stops: first-order optimality (tol 1e-8) or its acceptable level, here the
        # energy changing by less than ``tolerance`` at 5 iterations in a row (its dual
        # infeasibility stays at 1e4-1e6 in its own units); neither is the certificate
        ipopt_options = {"tol": 1e-8, "print_level": int(print_level), "acceptable_tol": 1e10,
                         "acceptable_obj_change_tol": float(tolerance), "acceptable_iter": 5,
                         "sb": "yes", "linear_solver": "mumps",
                         # the energy in its own units (gradient-based rescaling made the bound
                         # barrier outweigh it); no watchdog trial steps (they jump up x2-5 here);
                         # AMD ordering of the banded Hessian (MUMPS's automatic choice took twice
                         # as long per search direction: 0.8 against 0.4 s CPU, 4 s at 120 Hz)
                         "nlp_scaling_method": "none", "mu_init": 1e-6, "watchdog_shortened_iter_trigger": 0,
                         "mumps_pivot_order": 0, **(ipopt or {})}
        problem = {"x": x, "p": p, "f": f}
        ipopt_polish = polish in HESSIANS
        self._polish_hessian = HessianCallback(self, polish) if ipopt_polish else None
        self._polish_iterations = int(polish_iterations)

        def solver(name: str, callback: HessianCallback, iterations: int, **extra) -> ca.Function:
            return ca.nlpsol(name, "ipopt", problem, {
                "ipopt": {**ipopt_options, "max_iter": int(iterations), **extra}, "print_time": False,
                "error_on_fail": False, "hess_lag": callback, "grad_f": self._gradient,
                "iteration_callback": self._monitor})

        self._solver = solver("smooth_stage", self._hessian, max_iterations)
        # the second phase ends at the certificate (the monitor) or at its cap, not when the
        # energy falls by less than the tolerance per iteration (it does, long before a minimum)
        self._polisher = None if not ipopt_polish else solver("smooth_stage_polish", self._polish_hessian,
                                                            polish_iterations, acceptable_obj_change_tol=1e-12)
        self._value = ca.Function("energy", [x, p], [f])

    # ------------------------------------------------------------------ layout
    def _split(self, x, p):
        n_q, T, J = self.body.n_q, self.T, len(self.names)
        Q = ca.reshape(x[: n_q * T], n_q, T)
        theta = x[n_q * T:]
        Y = ca.reshape(p[: 3 * J * T], 3 * J, T)
        W = ca.reshape(p[3 * J * T: 4 * J * T], J, T)
        QBAR = ca.reshape(p[4 * J * T:], n_q, T)
        return Q, theta, Y, W, QBAR

    def parameters(self, y: np.ndarray, weights: np.ndarray, qbar: np.ndarray) -> np.ndarray:
        """p from observations ``y`` (T, J, 3) (NaN allowed where ``weights`` (T, J) is 0) and
        the pose prior's poses ``qbar`` (T, n_q) (the kinematic fit at the stage's frames)."""
        y = np.where(weights[:, :, None] > 0, np.nan_to_num(y), 0.0)
        qbar = np.asarray(qbar, float)
        if qbar.shape != (self.T, self.body.n_q):
            raise ValueError(f"qbar must be ({self.T}, {self.body.n_q}), got {qbar.shape}")
        return np.concatenate([y.reshape(self.T, -1).ravel(), np.asarray(weights, float).ravel(), qbar.ravel()])

    def pack(self, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
        return np.concatenate([np.asarray(q, float).ravel(), np.asarray(theta, float)])

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.T * self.body.n_q
        return np.asarray(x[:n]).reshape(self.T, self.body.n_q), np.asarray(x[n:])

    def bounds(self, theta_lower: np.ndarray, theta_upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.body.coordinates
        lo, hi = np.full(self.body.n_q, -np.inf), np.full(self.body.n_q, np.inf)
        for joint in ("l_elbow", "r_elbow", "l_knee", "r_knee"):
            lo[c.q_index(joint)], hi[c.q_index(joint)] = HINGE_FLEX_BOUNDS
        return (np.concatenate([np.tile(lo, self.T), theta_lower]),
                np.concatenate([np.tile(hi, self.T), theta_upper]))

    # ------------------------------------------------------------------ evaluation
    def terms(self, x: np.ndarray, p: np.ndarray) -> dict[str, float]:
        return {k: float(v) for k, v in zip(TERM_NAMES, self._terms(x, p))}

    def value(self, x: np.ndarray, p: np.ndarray) -> float:
        return float(self._value(x, p))

    def value_and_gradient(self, x: np.ndarray, p: np.ndarray) -> tuple[float, np.ndarray]:
        f, g = self._gradient.value_and_gradient(x, p)
        return f, g.copy()

    def hessian_nonzeros(self, x: np.ndarray, p: np.ndarray, exact: bool | str | None = None) -> np.ndarray:
        """Nonzeros (read only) of the upper triangle of the stage's Hessian
        (``assembly.sparsity``): as the stage's ``hessian`` says, or as ``exact`` says (True:
        exact, False: Gauss-Newton, or one of ``HESSIANS``: module docstring); exact and
        projected need the exact blocks (a stage with ``certify`` or such a ``hessian``)."""
        mode = self.hessian if exact is None else ("exact" if exact is True else exact or "gauss-newton")
        if mode not in HESSIANS:
            raise ValueError(f"exact must be a bool or one of {HESSIANS}, got {exact!r}")
        if mode != "gauss-newton" and not hasattr(self, "_dyn_h"):
            self._exact_blocks()
        # the last one kept (read only): IPOPT asks for it where the monitor just checked
        key = (mode, np.ascontiguousarray(x, float).tobytes() + np.ascontiguousarray(p, float).tobytes())
        if self._last_h is None or self._last_h[0] != key:
            self._last_h = (key, self._assemble(x, p, mode))
            self._last_h[1].setflags(write=False)
        return self._last_h[1]

    def _assemble(self, x: np.ndarray, p: np.ndarray, mode: str) -> np.ndarray:
        exact = mode != "gauss-newton"
        n_q, T = self.body.n_q, self.T
        b = self._blocks.at(x, p)
        a = self.assembly
        store = a.store()
        a.add_windows(store, b.frame[0], 1)
        diagonal = store[0][:, 0]
        diagonal[:, np.arange(n_q), np.arange(n_q)] += self.fns.pose_curvature
        a.add_windows(store, b.pair[0], 2)
        y, Jt = b.y, b.Jt                                 # (T-2, rows), (T-2, k3, rows): J^T
        n_tau = self.fns.dynamics.size1_out(1)
        count = np.full(T - 2, 2.0)
        count[0] = count[-1] = 1.0
        curv = np.tile(self._root_curvature, (T - 2, 1))
        curv[:, :n_tau] = count[:, None]
        if exact:
            inner = self._second_order(b.windows, b.theta, multipliers(y, n_tau, self._root_curvature), mode)
        Jts = Jt[:, :, :n_tau]
        # in chunks of CHUNK windows: the (T-2) k3 x k3 products would be 50-100 MB for 4-8 s
        # at 120 Hz, and adding them from memory made the assembly grow faster than T
        for s0 in range(0, T - 2, CHUNK):
            s1 = min(T - 2, s0 + CHUNK)
            J = Jt[s0:s1]
            Hd = np.matmul(J * curv[s0:s1, None, :], J.transpose(0, 2, 1), out=self._work["dynamics"][:s1 - s0])
            if exact:
                Hd += inner[s0:s1]
            a.add_windows(store, Hd, 3, start=s0)
            c1 = min(s1, T - 3)
            if c1 > s0:
                cross = np.matmul(Jts[s0:c1], Jts[s0 + 1:c1 + 1].transpose(0, 2, 1), out=self._work["cross"][:c1 - s0])
                np.negative(cross, out=cross)
                a.add_cross(store, cross, 3, start=s0)
        store[2][:] += np.asarray(self._grav_h(b.theta)[0])
        return a.nonzeros()

    def _exact_blocks(self) -> None:
        """Build the exact second-order blocks (a stage with ``certify``, on first use)."""
        if not self.certify:
            raise ValueError("the exact Hessian needs a stage built with certify or hessian='exact'/'projected'")
        blocks = window_functions(self.fns, self.body.n_q, self.body.n_v, len(self.names), exact=True, split=self.split)
        self._dyn_h = (SplitSecondOrder(blocks, self.T - 2, self.threads, self._dyn_j.residual) if self.split else
                       SecondOrder(blocks, self.T - 2, self.threads))

    def _second_order(self, windows, theta, mu, mode: str) -> np.ndarray:
        """Hess(mu_t . y_t) of each window (T-2, k3, k3), exact or ``projected``; the last
        (x, p) one is kept (the certificate and IPOPT's Hessian at the same iterate)."""
        key = b"".join(np.ascontiguousarray(a).tobytes() for a in (*windows[:3], theta, mu))
        if self._inner is None or self._inner[0] != key:
            self._inner = (key, self._dyn_h(*windows[:3], theta, mu)[0])
        inner = self._inner[1]
        if mode == "projected":
            inner = positive_part(inner)
        return inner

    def hessian_dense(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The full symmetric Hessian as a dense array (for tests on tiny problems)."""
        upper = np.asarray(ca.DM(self.assembly.sparsity, self.hessian_nonzeros(x, p)).full())
        return upper + np.triu(upper, 1).T

    def remaining_decrease(self, x: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
                           model: str | None = None) -> float:
        """g^T H^-1 g / 2 over the unknowns not held at a bound (nor fixed): the energy
        decrease a Newton step of the quadratic model with Hessian H still promises at x
        (energy units; 0 at a stationary point, and unlike the gradient's size independent
        of how the unknowns are scaled). ``model``: "exact" (the stage's default with
        ``certify``): H the exact Hessian, inf unless H is positive definite there, so that
        a small value certifies a local minimum (the second-order sufficient condition, to
        the tolerance); "gauss-newton" (the default without): H Gauss-Newton, inf where the
        value is negative."""
        model = model or ("exact" if self.certify else "gauss-newton")
        _, g = self.value_and_gradient(x, p)
        held = ((x <= lbx + 1e-9) & (g > 0)) | ((x >= ubx - 1e-9) & (g < 0)) | (lbx >= ubx)
        free = np.flatnonzero(~held)
        sps = self.assembly.sparsity
        upper = sp.csc_matrix((self.hessian_nonzeros(x, p, exact=model), sps.row(), sps.colind()),
                              shape=(self.n_x, self.n_x))
        H = (upper + sp.triu(upper, 1).T).tocsc()[free][:, free]
        H = (H + sp.identity(len(free)) * (1e-12 * max(abs(H.diagonal()).max(), 1.0))).tocsc()
        value, indefinite = newton_decrement(H, g[free])
        # the robust terms (Student-t data, support) curve down away from their minimum, so
        # even the Gauss-Newton H can be indefinite; a NEGATIVE g^T H^-1 g / 2 promises no
        # finite decrease (read as "converged" it stopped opensim walk-relative's first 0.6 s
        # at -743 after 25 iterations, far from its optimum)
        return math.inf if value < 0 or (model == "exact" and indefinite is not False) else value

    # ------------------------------------------------------------------ solving
    def _ipopt(self, solver: ca.Function, x0: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
               model: str) -> tuple[np.ndarray, str, int, float | None]:
        """One IPOPT run watched by the monitor (checking ``model``'s decrement): (x, status,
        iterations, the certificate where the monitor computed it where it stopped, or None)."""
        self._monitor.reset((p, lbx, ubx), model)
        with recorded_interrupts() as received:
            try:
                result = solver(x0=x0, p=p, lbx=lbx, ubx=ubx)
            finally:
                converged, self._monitor.context = self._monitor.converged, None
                uncertified = self._monitor.uncertified
        stats = solver.stats()
        if received:
            # a SIGINT during the solve (IPOPT reports it as a failed status): stop the caller
            raise KeyboardInterrupt(f"stage solve interrupted (IPOPT: {stats['return_status']})")
        status = str(stats["return_status"])
        if converged is not None and status == "User_Requested_Stop":
            # stopped by the monitor: the iterate it checked (IPOPT returns that one)
            x, certificate, status = converged
            return np.clip(x, lbx, ubx), status, int(stats["iter_count"]), certificate
        if uncertified is not None and status == "User_Requested_Stop":
            # the monitor's other stop (stage_monitor.HANDOVER): its iterate and certificate
            x, certificate = uncertified
            return np.clip(x, lbx, ubx), HANDOVER, int(stats["iter_count"]), certificate
        return np.clip(np.asarray(result["x"]).ravel(), lbx, ubx), status, int(stats["iter_count"]), None

    def solve(self, q0: np.ndarray, theta0: np.ndarray, p: np.ndarray, theta_lower: np.ndarray,
              theta_upper: np.ndarray) -> StageSolution:
        """IPOPT with the stage's Hessian; with ``certify``, a stage counts as converged only
        where the exact Newton decrement certifies a local minimum (:meth:`remaining_decrease`),
        and one the first run did not certify is continued from where it stopped by a
        second run (``polish``, at most ``polish_iterations``: module docstring)."""
        lbx, ubx = self.bounds(theta_lower, theta_upper)
        x0 = np.clip(self.pack(q0, theta0), lbx, ubx)
        start = time.perf_counter()
        x, status, iterations, certificate = self._ipopt(self._solver, x0, p, lbx, ubx, "gauss-newton")
        if status != CONVERGED and self._polisher is not None:
            x, status, more, certificate = self._ipopt(self._polisher, x, p, lbx, ubx, "exact")
            iterations += more
        elif status != CONVERGED and self.polish == "newton":
            x, status, more, certificate, _ = newton_polish(self, x, p, lbx, ubx, self._polish_iterations)
            iterations += more
        terms = self.terms(x, p)
        energy = abs(sum(terms.values()))
        scale = self.tolerance * max(1.0, energy)
        decrement = "exact" if self.certify else "gauss-newton"
        if certificate is not None:
            remaining = certificate
        elif self.certify:
            # the certificate where the Gauss-Newton decrement is within CERTIFY_WITHIN
            # tolerances; further out the stage is not converged without it (conservative)
            remaining = self.remaining_decrease(x, p, lbx, ubx, model="gauss-newton")
            if remaining <= CERTIFY_WITHIN * scale:
                remaining = self.remaining_decrease(x, p, lbx, ubx)
            else:
                decrement = "gauss-newton"
        else:
            remaining = self.remaining_decrease(x, p, lbx, ubx)
        wall = time.perf_counter() - start
        q, theta = self.unpack(x)
        if self.certify:
            success = decrement == "exact" and remaining <= scale
        else:
            # IPOPT's acceptable level here is the energy no longer moving, which a line search
            # cutting every step also produces: it counts only if the model agrees
            success = status in ("Solve_Succeeded", CONVERGED_GN) or (
                status == "Solved_To_Acceptable_Level" and remaining <= scale)
        return StageSolution(q.copy(), theta.copy(), terms, success, status, iterations, wall, remaining, decrement)
