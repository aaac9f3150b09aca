"""One stage of the smoother: the whole-sequence NLP at one frame rate, built once per
(body, joints, frame count, rate) and solved by IPOPT with the exact gradient (casadi
reverse mode of the mapped energy) and the sparse Hessian (Gauss-Newton in E_root and
E_smooth by default, or exact) of :mod:`problems.smooth.hessian`, its blocks evaluated by
:class:`problems.smooth.mapped.Mapped` on ``threads`` threads.

Unknowns x = (q_0, ..., q_{T-1}, theta) (frame-major, theta last); parameters
p = (vec Y, vec W, vec QBAR): the observations (3J per frame, joint-major), their weights
(J per frame, 0 where missing) and the pose prior's poses (n_q per frame).

Convergence. IPOPT's first-order test (tol 1e-8 on the gradient) cannot be met here: the
Hessian's eigenvalues span 1e2 to 5e13 (1.5 s of the walk at 30 Hz), so rounding alone
leaves gradients of 1e-3 and more at the optimum. A stage has converged when the decrease
the Gauss-Newton model still promises (:meth:`Stage.remaining_decrease`, the Newton
decrement, independent of how the unknowns are scaled) is at most ``tolerance`` relative
to the energy: :class:`problems.smooth.stage_monitor.StageMonitor` checks that during the
solve and stops IPOPT there
(status ``CONVERGED``). Why it takes so many iterations (measured on that case): IPOPT's
line search cuts every Gauss-Newton step to 1/4-1/8; the stiff directions (eigenvalues
1e4-5e13) are modelled exactly, but along the flat ones (1e2-1e4) the energy curves 57
times more than the model says (exact Hessian: 32 against 0.57), 99 % of it from the
ankle-pronation torque smoothness, whose torques move with the contact forces the sole
heights gate. The exact Hessian does not help: it has 184 negative eigenvalues (down to
-3.3e9), and IPOPT's regularisation then stalls it. That was with Table 6.1's sigma_dtau
0.001 on the ankle pronation; the smoother's default is calibrated
(:data:`problems.smooth.smoother.CALIBRATED_SIGMA_DTAU_PRON`, 0.15, which says why), with which a
30 Hz stage of the first second of the OpenSim or DeepMimic walk (1.5 cm noise) converges
by the decrement test in 40-50 iterations without the touch factor of
:mod:`problems.smooth.forces` (default), in 40-70 to about 2e-3 of the energy with it.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from dynamics.body3d import Body3D
from problems.smooth.energy import THETA_NAMES, TERM_NAMES, build_energy, sequence_energy
from problems.smooth.hessian import N_THETA, HessianAssembly, window_functions
from problems.smooth.mapped import Mapped
from problems.smooth.stage_monitor import CONVERGED, StageMonitor, recorded_interrupts
from problems.smooth.weights import ContactConstants, Weights

HESSIANS = ("gauss-newton", "exact")
"""``exact``: the exact Hessian; ``gauss-newton``: the same without the second derivatives
of the inverse dynamics in E_root and E_smooth (their J^T Q J part only; every other term
exact), positive semidefinite there and far cheaper."""
CHUNK = 32
"""Windows whose inverse-dynamics blocks are multiplied and added at a time (cache-sized)."""
THREADS = min(2, os.cpu_count() or 1)
"""Threads the Hessian blocks are evaluated on by default (the results do not depend on it)."""
HINGE_FLEX_BOUNDS = (math.radians(-20.0), math.radians(170.0))
"""Elbow and knee flexion range (rad), as the kinematic fit: no mirrored limbs."""


@dataclass(frozen=True)
class StageSolution:
    """The optimum of one stage: poses (T, n_q), theta (8), each energy term, IPOPT's
    verdict, whether it counts as converged (``success``) and ``remaining``, the decrease
    of the energy the Gauss-Newton model still predicts there (:meth:`Stage.remaining_decrease`)."""

    q: np.ndarray
    theta: np.ndarray
    energy: dict[str, float]
    success: bool
    status: str
    iterations: int
    wall_time: float
    remaining: float


class _Hessian(ca.Callback):
    """hess_lag(x, p, lam_f, lam_g) -> lam_f * (upper triangle of the exact Hessian)."""

    def __init__(self, stage: "Stage"):
        ca.Callback.__init__(self)
        self._stage = stage
        self.construct("smooth_hessian", {})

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
        return [ca.DM(self._stage.assembly.sparsity, lam_f * self._stage.hessian_nonzeros(x, p))]


class Stage:
    """The NLP of one stage (module docstring)."""

    def __init__(self, body: Body3D, names: tuple[str, ...], up: np.ndarray, n_frames: int, rate_hz: float,
                 weights: Weights, root_relative: bool = False, contact: ContactConstants = ContactConstants(),
                 contact_segments: tuple[str, ...] | None = None, max_iterations: int = 200,
                 tolerance: float = 1e-4, print_level: int = 0, hessian: str = "gauss-newton",
                 ipopt: dict | None = None, threads: int = THREADS,
                 tilt_prior: tuple[float, float] | None = None):
        T = int(n_frames)
        if hessian not in HESSIANS:
            raise ValueError(f"hessian must be one of {HESSIANS}, got {hessian!r}")
        self.hessian = hessian
        self.tolerance = float(tolerance)
        if T < 4:
            raise ValueError(f"a stage needs at least 4 frames, got {T}")
        self.body, self.names, self.T, self.rate_hz = body, tuple(names), T, float(rate_hz)
        self.up = np.asarray(up, float) / np.linalg.norm(up)
        n_q, J = body.n_q, len(names)
        self.n_x, self.n_p = T * n_q + N_THETA, 4 * J * T + n_q * T
        self.fns = build_energy(body, self.names, self.up, rate_hz, weights, root_relative, contact, contact_segments,
                                tilt_prior)
        w8 = weights.at_rate(rate_hz)
        self.weights = w8
        self._root_curvature = np.concatenate([np.zeros(self.fns.dynamics.size1_out(1)),
                                               np.full(3, 1 / w8.sigma_rf**2), np.full(3, 1 / w8.sigma_rtau**2),
                                               # foot residuals (problems.smooth.foot_terms): weight 1
                                               np.ones(0 if self.fns.foot is None else self.fns.foot.size1_out(0))])
        exact_blocks = hessian == "exact"
        blocks = window_functions(self.fns, n_q, body.n_v, J, exact=exact_blocks)
        self.threads = int(threads)
        self._frame_h = Mapped(blocks["frame"], T, self.threads, shared=(1,))
        self._pair_h = Mapped(blocks["pair"], T - 1, self.threads, shared=(2,))
        self._dyn_j = Mapped(blocks["jacobian"], T - 2, self.threads, shared=(3,))
        if exact_blocks:
            self._dyn_h = Mapped(blocks["dynamics"], T - 2, self.threads, shared=(3,))
        self._grav_h = blocks["gravity"]
        self.assembly = HessianAssembly(T, n_q)
        k3 = 3 * n_q + N_THETA
        self._work = {"dynamics": np.empty((min(CHUNK, T - 2), k3, k3)), "cross": np.empty((min(CHUNK, T - 3), k3, k3))}

        x, p = ca.MX.sym("x", self.n_x), ca.MX.sym("p", self.n_p)
        terms = sequence_energy(self.fns, *self._split(x, p))
        self._terms = ca.Function("terms", [x, p], [terms[k] for k in TERM_NAMES])
        f = sum(terms.values())
        self._hessian = _Hessian(self)
        self._monitor = StageMonitor(self)
        # IPOPT's own tests: first-order optimality (tol 1e-8, scaled) -> Solve_Succeeded; or,
        # its "acceptable" level -> Solved_To_Acceptable_Level, which here is the relative
        # change of the energy below ``tolerance`` at 5 iterations in a row (the dual
        # infeasibility of this stiff energy stays at 1e4-1e6 in its own units while the
        # energy has stopped moving, so its acceptable test is left at IPOPT's default
        # acceptable_dual_inf_tol 1e10 and acceptable_tol set to match); :meth:`solve` then
        # checks that stop against the Gauss-Newton model (:meth:`remaining_decrease`)
        options = {"ipopt": {"max_iter": int(max_iterations), "tol": 1e-8, "print_level": int(print_level),
                             "acceptable_tol": 1e10, "acceptable_obj_change_tol": float(tolerance),
                             "acceptable_iter": 5,
                             "sb": "yes", "linear_solver": "mumps",
                             # the energy is in its own units (no gradient-based rescaling, which
                             # made the bound barrier outweigh it) and the bounds rarely bind
                             "nlp_scaling_method": "none", "mu_init": 1e-6,
                             # no watchdog trial steps: on this energy they jump up (x2-5) and
                             # cost the following iterations
                             "watchdog_shortened_iter_trigger": 0,
                             # AMD ordering of the banded Hessian: MUMPS's automatic choice
                             # took twice as long per iteration (4 s walk at 120 Hz: 0.8 ->
                             # 0.4 s CPU per search direction)
                             "mumps_pivot_order": 0, **(ipopt or {})},
                   "print_time": False, "error_on_fail": False, "hess_lag": self._hessian,
                   "iteration_callback": self._monitor}
        self._solver = ca.nlpsol("smooth_stage", "ipopt", {"x": x, "p": p, "f": f}, options)
        self._value = ca.Function("energy", [x, p], [f])
        self._gradient = ca.Function("energy_gradient", [x, p], [f, ca.gradient(f, x)])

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
        f, g = self._gradient(x, p)
        return float(f), np.asarray(g).ravel()

    def hessian_nonzeros(self, x: np.ndarray, p: np.ndarray, exact: bool | None = None) -> np.ndarray:
        """Nonzeros of the upper triangle of the stage's Hessian (``assembly.sparsity``):
        exact or Gauss-Newton as the stage's ``hessian`` says, or as ``exact`` says (exact
        needs a stage built with ``hessian="exact"``)."""
        exact = self.hessian == "exact" if exact is None else bool(exact)
        if exact and self.hessian != "exact":
            raise ValueError("the exact Hessian needs a stage built with hessian='exact'")
        n_q, T, J = self.body.n_q, self.T, len(self.names)
        X = np.asarray(x[: n_q * T], float).reshape(T, n_q)          # C order = casadi n_q x T
        theta = np.asarray(x[n_q * T:], float)
        Y = p[: 3 * J * T]                                             # (T, J, 3) = casadi 3 x JT
        W = p[3 * J * T: 4 * J * T]                                    # (T, J) = casadi J x T
        a = self.assembly
        store = a.store()
        (H,) = self._frame_h(X, theta, Y, W)
        a.add_windows(store, H, 1)
        diagonal = store[0][:, 0]
        diagonal[:, np.arange(n_q), np.arange(n_q)] += self.fns.pose_curvature
        (H,) = self._pair_h(X[:-1], X[1:], theta)
        a.add_windows(store, H, 2)
        windows = (X[:-2], X[1:-1], X[2:], theta)
        y, Jt = self._dyn_j(*windows)                     # (T-2, 1, 29), (T-2, k3, 29): J^T
        y = y[:, 0]
        n_tau = self.fns.dynamics.size1_out(1)
        count = np.full(T - 2, 2.0)
        count[0] = count[-1] = 1.0
        curv = np.tile(self._root_curvature, (T - 2, 1))
        curv[:, :n_tau] = count[:, None]
        if exact:
            s = y[:, :n_tau]
            lam = np.zeros_like(s)
            diff = s[1:] - s[:-1]
            lam[1:] += diff
            lam[:-1] -= diff
            mu = np.concatenate([lam, y[:, n_tau:] * self._root_curvature[n_tau:]], axis=1)
            inner = self._dyn_h(*windows[:3], theta, mu)[0]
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
        store[2][:] += np.asarray(self._grav_h(theta))
        return a.nonzeros()

    def hessian_dense(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The full symmetric Hessian as a dense array (for tests on tiny problems)."""
        upper = np.asarray(ca.DM(self.assembly.sparsity, self.hessian_nonzeros(x, p)).full())
        return upper + np.triu(upper, 1).T

    def remaining_decrease(self, x: np.ndarray, p: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> float:
        """g^T H^-1 g / 2 with the Gauss-Newton Hessian H over the unknowns not held at a
        bound: the energy decrease a Newton step of the Gauss-Newton model still promises
        at x (energy units; 0 at a stationary point, and unlike the gradient's size
        independent of how the unknowns are scaled); inf where that is negative (H
        indefinite along the step: the model is unbounded below)."""
        _, g = self.value_and_gradient(x, p)
        held = ((x <= lbx + 1e-9) & (g > 0)) | ((x >= ubx - 1e-9) & (g < 0))
        free = np.flatnonzero(~held)
        sps = self.assembly.sparsity
        upper = sp.csc_matrix((self.hessian_nonzeros(x, p, exact=False), sps.row(), sps.colind()),
                              shape=(self.n_x, self.n_x))
        H = (upper + sp.triu(upper, 1).T).tocsc()[free][:, free]
        H = (H + sp.identity(len(free)) * (1e-12 * max(abs(H.diagonal()).max(), 1.0))).tocsc()
        value, _ = newton_decrement(H, g[free])
        # the terms other than E_root and E_smooth enter exactly, and the robust ones (the
        # Student-t data term, the support term) curve down away from their minimum, so H
        # can be indefinite; a NEGATIVE g^T H^-1 g / 2 means the model is unbounded below
        # along the step and promises no finite decrease (read as "converged" it stopped a
        # stage far from its optimum: opensim walk-relative, first 0.6 s, -743 after 25
        # iterations, with the support term)
        return math.inf if value < 0 else value

    # ------------------------------------------------------------------ solving
    def solve(self, q0: np.ndarray, theta0: np.ndarray, p: np.ndarray, theta_lower: np.ndarray,
              theta_upper: np.ndarray) -> StageSolution:
        lbx, ubx = self.bounds(theta_lower, theta_upper)
        x0 = np.clip(self.pack(q0, theta0), lbx, ubx)
        start = time.perf_counter()
        self._monitor.reset((p, lbx, ubx))
        with recorded_interrupts() as received:
            try:
                result = self._solver(x0=x0, p=p, lbx=lbx, ubx=ubx)
            finally:
                converged, self._monitor.context = self._monitor.converged, None
        if received:
            # a SIGINT during the solve (IPOPT reports it as a failed status): stop the caller
            raise KeyboardInterrupt(f"stage solve interrupted (IPOPT: {self._solver.stats()['return_status']})")
        wall = time.perf_counter() - start
        stats = self._solver.stats()
        status = str(stats["return_status"])
        if converged is not None and status == "User_Requested_Stop":
            # stopped by the monitor: the iterate it checked (IPOPT returns that one)
            status, (x, remaining) = CONVERGED, converged
            x = np.clip(x, lbx, ubx)
            terms = self.terms(x, p)
        else:
            x = np.clip(np.asarray(result["x"]).ravel(), lbx, ubx)
            terms = self.terms(x, p)
            remaining = self.remaining_decrease(x, p, lbx, ubx)
        q, theta = self.unpack(x)
        # IPOPT's acceptable level here is the energy no longer moving, which a line search
        # cutting every step also produces: it counts only if the model agrees
        success = status in ("Solve_Succeeded", CONVERGED) or (
            status == "Solved_To_Acceptable_Level" and remaining <= self.tolerance * max(1.0, abs(sum(terms.values()))))
        return StageSolution(q.copy(), theta.copy(), terms, success, status, int(stats["iter_count"]), wall, remaining)


def newton_decrement(H: sp.csc_matrix, rhs: np.ndarray) -> tuple[float, bool]:
    """(rhs^T H^-1 rhs / 2, whether H is indefinite) for a sparse symmetric H. The natural
    order without pivoting keeps the band (frames) and the arrow (theta last): 0.2 s for 4 s
    at 120 Hz against 4 s for SuperLU's default; unpivoted, H = L D L^T with D = diag(U), so
    the pivots' signs are H's inertia. The pivoted solve is the fallback if that is not
    accurate (then indefiniteness is not detected here)."""
    try:
        lu = spla.splu(H, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        step = lu.solve(rhs)
        unpivoted = np.array_equal(lu.perm_r, np.arange(len(rhs))) and np.array_equal(lu.perm_c, lu.perm_r)
        indefinite = unpivoted and bool(np.any(lu.U.diagonal() < 0))
    except RuntimeError:                      # an exactly zero pivot
        step, indefinite = np.full_like(rhs, np.nan), False
    if not np.all(np.isfinite(step)) or np.linalg.norm(H @ step - rhs) > 1e-8 * np.linalg.norm(rhs):
        step = spla.spsolve(H, rhs)
    return float(0.5 * rhs @ step), indefinite


THETA_INDEX = {name: i for i, name in enumerate(THETA_NAMES)}
