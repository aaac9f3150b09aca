"""All particles of a planar hybrid walker advanced one tracker frame at once.

One CasADi Function, ``substep`` (x, p, active, w, h) -> (x_next, event values, armed), is a
classical RK4 step of length h (s) of the walker's equations of motion (from its
``dynamics`` Function: Mbar, F) with the active knee limits held (thesis (4.8)) and extra
generalized torques w; it is written for one
particle and evaluated on (rows, N) matrices (``compiled.evaluate``), optionally as
compiled C. A frame of 1/fps s is ``substeps`` RK4 steps, as the thesis integrates
(RK4 at 1/30 s; substeps refine it). Events are located per particle inside the step
with the semantics of ``ocp.simulate.simulate_rk4``:

* an event function crosses zero downward over a substep (the heel-strike guard only
  while armed, knee limits a_j^T u - b_j while inactive, their constraint torque tau_v
  while active); the crossing time is found by a vectorised root find (Illinois false
  position) on the length of an RK4 step from the substep's start, to an event value
  within 1e-14 of zero on the far side (or a bracket of 1e-12 h);
* heel strike: the impact map (toe-off impulse, inelastic strike, leg swap) is applied to
  just those particles, with controls from a callback (the priors draw the toe-off impulse
  from the pre-collision state there); the stance origin moves forward by
  ``origin_shift``; limits reached or pushed into are settled as in ``ocp.simulate``;
* knee limit reached: velocity into it removed (4.6), active while pushed into (4.7);
  released when tau_v crosses zero;
then each particle integrates the rest of its frame. States are rows: x (N, nx).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from problems.track.priors.compiled import compile_functions, evaluate

ON_LIMIT_TOL = 1e-9
EVENT_TOL = 1e-14
StrikeControls = Callable[[np.ndarray, np.ndarray, np.ndarray], "np.ndarray | tuple[np.ndarray, np.ndarray]"]
"""(particle indices, pre-collision states (n, nx), frame controls (n, np)) -> impact controls
(n, np), or (impact controls, controls for the rest of the frame) (both (n, np)): a prior
that sets the new stride's controls at heel strike makes them act from the strike on."""


@dataclass(frozen=True)
class FrameResult:
    """States after one frame: ``x`` (N, nx), ``active`` (N, n_limits) 0/1 limit flags,
    ``strikes`` (N,) heel strikes during the frame, ``shift`` (N,) total forward move of the
    stance origin (m, slope frame), ``events`` (N,) all events handled, ``strike_time``
    (N,) time of the last heel strike after the frame's start (s; NaN without one)."""

    x: np.ndarray
    active: np.ndarray
    strikes: np.ndarray
    shift: np.ndarray
    events: np.ndarray
    strike_time: np.ndarray


def generalized_torque_matrix(walker, torques: tuple[tuple[int, int | None], ...]) -> np.ndarray:
    """(n_q, k) map from k joint torques (each +tau on part ``on``, -tau on part ``against``
    or the ground when None) to generalized forces: T_angle^T of the parts' angle rows,
    taken from the walker's own kinematic map (constant for walkers with absolute angles)."""
    u = ca.SX.sym("u", walker.n_q)
    z, _ = walker.parts_state(ca.vertcat(u, ca.SX.zeros(walker.n_q)))
    jac = ca.Function("tj", [u], [ca.jacobian(z, u)])(np.zeros(walker.n_q))
    jac = np.asarray(jac)
    columns = []
    for on, against in torques:
        f = np.zeros(jac.shape[0])
        f[3 * on + 2] += 1.0
        if against is not None:
            f[3 * against + 2] -= 1.0
        columns.append(jac.T @ f)
    return np.array(columns).T.reshape(walker.n_q, len(torques))


class WalkerStepper:
    """Vectorised hybrid integration of ``walker`` (a ``dynamics.walkers.PlanarWalker``).

    ``fps`` frames per second, ``substeps`` RK4 steps per frame, ``torque_map`` (n_q, n_w)
    generalized-force matrix of the extra torque inputs w (None: no extra inputs).
    """

    def __init__(self, walker, fps: float, substeps: int = 8, torque_map: np.ndarray | None = None,
                 bisections: int = 60, compile_c: bool = True):
        if fps <= 0 or substeps < 1:
            raise ValueError(f"need fps > 0 and substeps >= 1, got {fps}, {substeps}")
        self.walker = walker
        self.fps = float(fps)
        self.substeps = int(substeps)
        self.bisections = int(bisections)
        self.n_q, self.nx = walker.n_q, 2 * walker.n_q
        self.n_p = len(walker.control_names)
        self.n_limits = walker.n_limits
        self.limit_rows = np.asarray(walker.limit_rows, dtype=float).reshape(self.n_limits, self.n_q)
        self.torque_map = np.zeros((self.n_q, 0)) if torque_map is None else np.asarray(torque_map, dtype=float)
        self.n_w = self.torque_map.shape[1]
        self.functions = compile_functions(self._build(), f"walker_{walker.name}", compile_c)
        self._maps: dict = {}

    def _build(self) -> list[ca.Function]:
        w_ = self.walker
        x = ca.SX.sym("x", self.nx)
        p = ca.SX.sym("p", self.n_p)
        a = ca.SX.sym("active", self.n_limits)
        w = ca.SX.sym("w", self.n_w)
        h = ca.SX.sym("h")
        A = ca.DM(self.limit_rows)

        def rhs_and_tau(xx):
            M, F = w_.dynamics(xx, p)
            F = F + ca.DM(self.torque_map) @ w
            if not self.n_limits:
                return ca.vertcat(xx[self.n_q:], ca.solve(M, F)), ca.SX.zeros(0, 1)
            # (4.8) by the Schur complement of the KKT system of ``tmt.limit_constrained_
            # accelerations`` (the same solution, one 5x5 solve with three right-hand sides):
            # uddot = M^-1 (F + A^T tau), tau = -S^-1 D A M^-1 F, S = D A M^-1 A^T D + (I - D)
            y = ca.solve(M, ca.horzcat(F, A.T))
            d = ca.diag(a)
            schur = d @ A @ y[:, 1:] @ d + ca.diag(1 - a)
            tau = -ca.solve(schur, d @ A @ y[:, 0])
            uddot = y[:, 0] + y[:, 1:] @ tau
            return ca.vertcat(xx[self.n_q:], uddot), tau

        def event_values(xx):
            value, armed = w_.heel_strike(xx)
            if not self.n_limits:
                return value, armed
            tau = rhs_and_tau(xx)[1]
            g = A @ xx[:self.n_q]
            return ca.vertcat(value, ca.if_else(a > 0, tau, g)), armed

        f = lambda xx: rhs_and_tau(xx)[0]  # noqa: E731
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x_next = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        values, armed = event_values(x_next)
        v0, armed0 = event_values(x)
        xs = ca.SX.sym("xs", self.nx)
        return [
            ca.Function("substep", [x, p, a, w, h], [x_next, values, armed]),
            ca.Function("events", [x, p, a, w], [v0, armed0]),
            ca.Function("impact", [x, p], [w_.impact(x, p), w_.origin_shift(x)]),
            ca.Function("limit_stop", [x, a], [w_.limit_stop(x, a) if self.n_limits else x]),
            ca.Function("tau", [x, p, a, w], [rhs_and_tau(x)[1]]),
            ca.Function("limit_values", [xs], [A @ xs[:self.n_q]]),
            ca.Function("contact", [xs], [w_.points(xs)[0, 0]]),
            ca.Function("hip_height", [xs], [w_.points(xs)[1, list(w_.point_names).index("hip")]]),
        ]

    # -- numpy-side helpers, all on particle rows ------------------------------------------------
    def _call(self, name: str, *rows: np.ndarray) -> list[np.ndarray]:
        return evaluate(self.functions[name], *rows, maps=self._maps)

    def contact_x(self, x: np.ndarray) -> np.ndarray:
        """(N,) slope-frame x (m) of each particle's stance-foot ground contact, x (N, nx)."""
        return self._call("contact", x)[0][:, 0]

    def hip_height(self, x: np.ndarray) -> np.ndarray:
        """(N,) height (m) of each particle's hip above the slope, x (N, nx)."""
        return self._call("hip_height", x)[0][:, 0]

    def past_strike(self, x: np.ndarray, active: np.ndarray) -> np.ndarray:
        """(N,) bool: the heel-strike guard is armed and at or below zero, i.e. the swing foot
        is at or through the ground without the strike having been handled (a state the
        integration never reaches by itself; a displaced state can, and its strike would be
        missed: ``WalkerPrior.angle_sd`` excludes such states)."""
        n = x.shape[0]
        values, armed = self._call("events", x, np.zeros((n, self.n_p)), active, np.zeros((n, self.n_w)))
        return (armed[:, 0] > 0) & (values[:, 0] <= 0)

    def settle(self, x: np.ndarray, p: np.ndarray, active: np.ndarray, w: np.ndarray,
               released: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Limits reached or held are activated, their inward velocity removed, limits whose
        constraint torque pulls are released, pose projected onto the active boundaries
        (``ocp.simulate._Hybrid.settle_limits`` for many particles). Rows: x (n, nx),
        active (n, nl); ``released`` (n,) limit index kept inactive, -1 for none."""
        if not self.n_limits or x.shape[0] == 0:
            return x, active
        q = self.n_q
        g = self._call("limit_values", x)[0]
        gdot = x[:, q:] @ self.limit_rows.T
        active = (((g <= ON_LIMIT_TOL) & (gdot <= ON_LIMIT_TOL)) | (active > 0)).astype(float)
        if released is not None:
            rows = np.nonzero(released >= 0)[0]
            active[rows, released[rows]] = 0.0
        x = self._stop(x, active)
        for _ in range(self.n_limits):
            tau = self._call("tau", x, p, active, w)[0]
            releasing = ((active > 0) & (tau < 0)).any(axis=1)
            if not releasing.any():
                break
            rows = np.nonzero(releasing)[0]
            worst = np.argmin(np.where(active[rows] > 0, tau[rows], np.inf), axis=1)
            active[rows, worst] = 0.0
        return self._project(x, active), active

    def _stop(self, x: np.ndarray, active: np.ndarray) -> np.ndarray:
        rows = np.nonzero(active.any(axis=1))[0]
        if rows.size:
            x = x.copy()
            x[rows] = self._call("limit_stop", x[rows], active[rows])[0]
        return x

    def _project(self, x: np.ndarray, active: np.ndarray) -> np.ndarray:
        rows = np.nonzero(active.any(axis=1))[0]
        if not rows.size:
            return x
        act = active[rows]  # (n, nl)
        a = act[:, :, None] * self.limit_rows[None]  # inactive rows zeroed
        g = self._call("limit_values", x[rows])[0] * act
        gram = a @ a.transpose(0, 2, 1) + np.eye(self.n_limits)[None] * (1 - act)[:, :, None]
        lam = np.linalg.solve(gram, g[:, :, None])[:, :, 0]
        x = x.copy()
        x[rows, :self.n_q] -= np.einsum("nlq,nl->nq", a, lam)
        x[rows] = self._stop(x[rows], act)
        return x

    # -- one frame ---------------------------------------------------------------------------
    def advance(self, x: np.ndarray, p: np.ndarray, active: np.ndarray, w: np.ndarray,
                strike_controls: StrikeControls | None = None, duration=None) -> FrameResult:
        """Integrate every particle over one frame (or ``duration`` s, a scalar or (N,), in
        substeps of at most 1/(fps substeps) s). Rows: x (N, nx), p (N, np) controls held
        over the frame, active (N, nl), w (N, n_w) extra torques. ``strike_controls`` gives
        the controls of each heel strike (default: ``p``)."""
        X = np.array(x, dtype=float)
        n = X.shape[0]
        P = np.array(p, dtype=float).reshape(n, self.n_p)
        act = np.array(active, dtype=float).reshape(n, self.n_limits)
        W = np.asarray(w, dtype=float).reshape(n, self.n_w)
        dt = np.broadcast_to(np.asarray(1.0 / self.fps if duration is None else duration, dtype=float), (n,))
        hs = 1.0 / (self.fps * self.substeps)
        rem = dt.copy()
        strikes, events = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
        shift, strike_time = np.zeros(n), np.full(n, np.nan)
        values, armed = self._call("events", X, P, act, W)
        tol = 1e-12 * hs
        while True:
            idx = np.nonzero(rem > tol)[0]
            if not idx.size:
                break
            h = np.minimum(hs, rem[idx])
            xi, pi, ai, wi = X[idx], P[idx], act[idx], W[idx]
            x_new, v_new, arm_new = self._call("substep", xi, pi, ai, wi, h)
            crossed = (values[idx] > 0) & (v_new <= 0)
            crossed[:, 0] &= arm_new[:, 0] > 0
            hit = crossed.any(axis=1)
            ok = idx[~hit]
            X[ok], values[ok], armed[ok] = x_new[~hit], v_new[~hit], arm_new[~hit]
            rem[ok] -= h[~hit]
            if not hit.any():
                continue
            j = idx[hit]
            t_event, x_event, v_event = self._locate(xi[hit], pi[hit], ai[hit], wi[hit], h[hit], crossed[hit],
                                                     values[j], v_new[hit])
            rem[j] -= t_event
            kind = np.argmin(np.where(crossed[hit], v_event, np.inf), axis=1)
            X[j], act[j], sh, P[j] = self._handle(j, kind, x_event, P[j], act[j], W[j], strike_controls)
            heel = j[kind == 0]
            strikes[heel] += 1
            strike_time[heel] = dt[heel] - rem[heel]
            events[j] += 1
            shift[j] += sh
            values[j], armed[j] = self._call("events", X[j], P[j], act[j], W[j])
        return FrameResult(X, act, strikes, shift, events, strike_time)

    def _locate(self, x, p, a, w, h, crossed, before, after) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """First crossing time of each particle: Illinois false position on
        g(t) = min over its crossed event functions of their values after an RK4 step of
        length t, bracketed by g(0) = ``before`` > 0 >= g(h) = ``after``; the upper end
        always has g <= 0 (the event has happened there). Stops per particle when
        g(upper) >= -EVENT_TOL or the bracket is below 1e-12 h, at most ``bisections``
        iterations; each particle's iterates do not depend on the others."""
        g = lambda v, rows: np.min(np.where(crossed[rows], v, np.inf), axis=1)  # noqa: E731
        every = np.arange(len(h))
        lo, hi = np.zeros_like(h), h.copy()
        g_lo, g_hi = g(before, every), g(after, every)
        side = np.zeros(len(h), dtype=int)
        todo = np.nonzero((g_hi < -EVENT_TOL) & (hi - lo > 1e-12 * h))[0]
        for _ in range(self.bisections):
            if not todo.size:
                break
            t = hi[todo] - g_hi[todo] * (hi[todo] - lo[todo]) / (g_hi[todo] - g_lo[todo])
            inside = (t > lo[todo]) & (t < hi[todo])
            t = np.where(inside, t, 0.5 * (lo[todo] + hi[todo]))
            gt = g(self._call("substep", x[todo], p[todo], a[todo], w[todo], t)[1], todo)
            past = gt <= 0
            up, down = todo[past], todo[~past]
            hi[up], g_hi[up] = t[past], gt[past]
            g_lo[up] = np.where(side[up] == 1, 0.5 * g_lo[up], g_lo[up])
            lo[down], g_lo[down] = t[~past], gt[~past]
            g_hi[down] = np.where(side[down] == -1, 0.5 * g_hi[down], g_hi[down])
            side[up], side[down] = 1, -1
            todo = todo[(g_hi[todo] < -EVENT_TOL) & (hi[todo] - lo[todo] > 1e-12 * h[todo])]
        x_event, v_event, _ = self._call("substep", x, p, a, w, hi)
        return hi, x_event, v_event

    def _handle(self, particles, kind, x, p, active, w, strike_controls):
        """Apply each located event: heel strike (kind 0) or limit kind-1 reached/released."""
        active, shift, x, p = active.copy(), np.zeros(x.shape[0]), x.copy(), p.copy()
        released = np.full(x.shape[0], -1)
        heel = np.nonzero(kind == 0)[0]
        if heel.size:
            p_imp = p[heel] if strike_controls is None else strike_controls(particles[heel], x[heel].copy(),
                                                                            p[heel].copy())
            if isinstance(p_imp, tuple):
                p_imp, p[heel] = p_imp
            x[heel], s = self._call("impact", x[heel], np.asarray(p_imp, dtype=float))
            shift[heel] = s[:, 0]
            active[heel] = 0.0
        lim = np.nonzero(kind > 0)[0]
        if lim.size:
            jl = kind[lim] - 1
            reaching = active[lim, jl] == 0
            active[lim, jl] = np.where(reaching, 1.0, 0.0)
            released[lim[~reaching]] = jl[~reaching]
        x, active = self.settle(x, p, active, w, released)
        return x, active, shift, p
