"""Once-per-step feedback that returns a walker to a chosen cyclic gait: the linearised
stride map about each gait of a table and its discrete LQR gain.

Why: the thesis's walker prior keeps walking because the controls drawn at each heel
strike depend on the walker's state there (its impulse fit, Fig. 3.4, "the vicinity of
those that produce cyclic gaits"). Fitting the controls across the table's gaits alone
does not return a perturbed walker to any cycle (measured: ``problems.track.priors.falls``).
This module gives the state-conditioned controls explicitly: for gait r with
pre-collision state z*_r on the Poincare section (just before heel strike) and controls
u*_r, the stride map z_{k+1} = F(z_k, u_k) (impact with u_k at strike k, then the flow
with u_k to strike k+1) is linearised,

    dz_{k+1} = A_r dz_k + B_r du_k,

by central differences of all perturbed strides at once on the vectorised stepper, and
du_k = -K_r dz_k with K_r the infinite-horizon discrete LQR gain for weights
Q = diag(1/z_scale^2), R = diag(1/u_scale^2). The closed-loop multipliers eig(A - B K)
are reported (``closed_loop_radius``) so a caller can check that every gait is held.

Coordinates are the walker's: ``section(x_minus, p)`` maps the pre-collision state
(n, nx) at a heel strike (and the controls p of the stride that ends there) to z (n, m);
``start(z, p)`` gives the state (n, nx) from which the stride with controls p flows
(AW: z is the pre-collision state, start applies the impact; KW: z is the post-impact
state). Controls are the walker's control vector p (n, np) with ``control_columns`` the
entries the feedback sets (the others held at u*). SI units of the walker being stepped
(rad, rad/s, its controls' units).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg import solve_discrete_are

Section = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class StrideLinearisation:
    """Per gait r: ``z_star`` (R, m), ``p_star`` (R, np) full control vectors, ``A`` (R, m, m),
    ``B`` (R, m, c) for the ``control_columns`` (c,), ``gain`` (R, c, m)."""

    z_star: np.ndarray
    p_star: np.ndarray
    A: np.ndarray
    B: np.ndarray
    control_columns: tuple[int, ...]
    gain: np.ndarray

    @property
    def closed_loop_radius(self) -> np.ndarray:
        """(R,) largest |eigenvalue| of A - B K per gait (< 1: the gait is held)."""
        return np.max(np.abs(np.linalg.eigvals(self.A - self.B @ self.gain)), axis=1)

    @property
    def open_loop_radius(self) -> np.ndarray:
        """(R,) largest |Floquet multiplier| on the section without feedback."""
        return np.max(np.abs(np.linalg.eigvals(self.A)), axis=1)


def next_strikes(stepper, x: np.ndarray, p: np.ndarray, max_seconds: float) -> np.ndarray:
    """(n, nx) pre-collision states at the next heel strike of each stride that flows from
    ``x`` (n, nx) with controls ``p`` (n, np); NaN rows for strides without a strike within
    ``max_seconds`` s."""
    n = x.shape[0]
    x = np.array(x, dtype=float)
    active = np.zeros((n, stepper.n_limits))
    w = np.zeros((n, stepper.n_w))
    if stepper.n_limits:
        x, active = stepper.settle(x, p, active, w)
    out = np.full((n, stepper.nx), np.nan)
    done = np.zeros(n, dtype=bool)

    def record(idx: np.ndarray, xm: np.ndarray, pp: np.ndarray) -> np.ndarray:
        rows = live[idx]
        first = ~done[rows]
        out[rows[first]] = xm[first]
        done[rows[first]] = True
        return pp

    for _ in range(int(np.ceil(max_seconds * stepper.fps))):
        live = np.nonzero(~done)[0]
        if not live.size:
            break
        with np.errstate(over="ignore", invalid="ignore"):
            r = stepper.advance(x[live], p[live], active[live], w[live], strike_controls=record)
        x[live], active[live] = r.x, r.active
    return out


def linearise(stepper, z_star: np.ndarray, p_star: np.ndarray, section: Section, start: Section,
              control_columns: tuple[int, ...], z_scale: np.ndarray, u_scale: np.ndarray,
              max_seconds: float, eps: float = 1e-5) -> StrideLinearisation:
    """Linearised stride maps and LQR gains about the gaits (z_star (R, m) on the section,
    p_star (R, np)); perturbation ``eps`` is relative to ``z_scale``/``u_scale``."""
    R, m = z_star.shape
    cols = list(control_columns)
    c = len(cols)
    dz = np.concatenate([np.eye(m) * z_scale, np.zeros((c, m))]) * eps  # (m + c, m)
    du = np.concatenate([np.zeros((m, c)), np.eye(c) * u_scale]) * eps
    signs = np.array([1.0, -1.0])
    z = (z_star[:, None, None, :] + signs[None, :, None, None] * dz[None, None]).reshape(-1, m)
    p = np.repeat(p_star[:, None, None, :], 2, axis=1).repeat(m + c, axis=2).copy()
    p[..., cols] += signs[None, :, None, None] * du[None, None]
    p = p.reshape(-1, p_star.shape[1])
    x_next = next_strikes(stepper, start(z, p), p, max_seconds)
    with np.errstate(invalid="ignore"):
        z_next = section(x_next, p).reshape(R, 2, m + c, m)
    jac = (z_next[:, 0] - z_next[:, 1]) / (2 * eps)  # (R, m + c, m): d z_next / d(scaled input)
    A = np.transpose(jac[:, :m] / z_scale[None, :, None], (0, 2, 1))
    B = np.transpose(jac[:, m:] / u_scale[None, :, None], (0, 2, 1))
    Q, Rw = np.diag(1.0 / z_scale ** 2), np.diag(1.0 / u_scale ** 2)
    gain = np.full((R, c, m), np.nan)
    for r in range(R):
        if np.all(np.isfinite(A[r])) and np.all(np.isfinite(B[r])):
            P = solve_discrete_are(A[r], B[r], Q, Rw)
            gain[r] = np.linalg.solve(Rw + B[r].T @ P @ B[r], B[r].T @ P @ A[r])
    return StrideLinearisation(z_star, np.asarray(p_star, float), A, B, tuple(control_columns), gain)


@dataclass(frozen=True)
class FeedbackWeights:
    """LQR weights as typical sizes: ``z_scale`` (m,) of section deviations, ``u_scale``
    (c,) of control changes (the walker's SI units); ``max_change`` (c,) caps |du|."""

    z_scale: tuple[float, ...]
    u_scale: tuple[float, ...]
    max_change: tuple[float, ...]


class GaitFeedback:
    """State-conditioned controls about the gaits of a table, linearised lazily per gait.

    ``z_star`` (R, m) section states and ``p_star`` (R, np) controls of the gaits (SI of
    ``stepper``'s walker); ``period`` (R,) s bounds the simulated strides.
    The linearisation of a gait is computed the first time it is needed (``prepare``)
    and kept on this object (a few tenths of a second per batch of gaits).
    """

    def __init__(self, stepper, z_star: np.ndarray, p_star: np.ndarray, period: np.ndarray,
                 section: Section, start: Section, control_columns: tuple[int, ...], weights: FeedbackWeights):
        self.stepper = stepper
        self.z_star = np.asarray(z_star, float)
        self.p_star = np.asarray(p_star, float)
        self.period = np.asarray(period, float)
        self.section, self.start = section, start
        self.control_columns = tuple(control_columns)
        self.weights = weights
        R, m, c = self.z_star.shape[0], self.z_star.shape[1], len(control_columns)
        self.gain = np.full((R, c, m), np.nan)
        self.A = np.full((R, m, m), np.nan)
        self.B = np.full((R, m, c), np.nan)
        self.ready = np.zeros(R, dtype=bool)

    def prepare(self, rows: np.ndarray) -> None:
        """Linearise the gaits ``rows`` not done yet."""
        todo = np.unique(np.asarray(rows, int).ravel())
        todo = todo[~self.ready[todo]]
        if not todo.size:
            return
        w = self.weights
        lin = linearise(self.stepper, self.z_star[todo], self.p_star[todo], self.section, self.start,
                        self.control_columns, np.asarray(w.z_scale, float), np.asarray(w.u_scale, float),
                        max_seconds=3.0 * float(self.period[todo].max()))
        self.gain[todo], self.A[todo], self.B[todo] = lin.gain, lin.A, lin.B
        self.ready[todo] = True

    def controls(self, rows: np.ndarray, weights: np.ndarray, z: np.ndarray) -> np.ndarray:
        """(n, np) controls for the strides that start at section states ``z`` (n, m)
        aiming at the gaits interpolated from ``rows`` (n, k) with ``weights`` (n, k)
        (fixed point, controls and gain alike): p* + clip(-K (z - z*))."""
        rows = np.asarray(rows, int)
        self.prepare(rows)
        w = np.asarray(weights, float)
        z_star = np.einsum("nk,nkm->nm", w, self.z_star[rows])
        p = np.einsum("nk,nkp->np", w, self.p_star[rows])
        gain = np.einsum("nk,nkcm->ncm", w, np.nan_to_num(self.gain[rows]))
        du = -np.einsum("ncm,nm->nc", gain, z - z_star)
        cap = np.asarray(self.weights.max_change, float)
        p[:, list(self.control_columns)] += np.clip(np.nan_to_num(du), -cap, cap)
        return p


@dataclass(frozen=True)
class GaitWalk:
    """Per-step random walk of the gait a particle aims at, in unit-walker units (leg 1 m):
    speed += N(0, speed_sd^2) km/h and step length += N(0, step_sd^2) m at every heel
    strike, clipped to the table's range; the target gait is the table row nearest to it."""

    speed_sd: float = 0.1
    step_sd: float = 0.01


def walk_targets(speed: np.ndarray, step: np.ndarray, walk: GaitWalk, table, rng: np.random.Generator
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(speed, step) after one step of ``walk`` from unit-walker targets (n,) each."""
    speed = np.clip(speed + walk.speed_sd * rng.standard_normal(speed.shape), table.speed.min(), table.speed.max())
    step = np.clip(step + walk.step_sd * rng.standard_normal(step.shape), table.step_length.min(),
                   table.step_length.max())
    return speed, step
