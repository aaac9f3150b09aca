"""Metropolis moves on the tracker's per-frame DOFs for the engine's annealed update
(``smc.Annealing``): MCMC kernels that leave p(s_t | s_{t-1}) g_t(s_t)^beta invariant, the
particle's history (s_{t-1}, s_{t-2}) fixed.

Both priors' free DOFs follow (3.17): given the two previous values, psi_t is Gaussian with
mean ``base`` = psi + dt alpha psidot + dt^2 k (rest - psi) and sd ``scale`` = dt^2 sigma,
truncated to the DOF's limits. Its density in psi_t is therefore, up to a constant fixed by
the history, exp(-(psi_t - base)^2 / (2 scale^2)) inside the limits and 0 outside, which is
all a Metropolis ratio needs. A move proposes a Gaussian random walk on one block of DOFs
(pelvis, torso, each leg), all particles at once, and accepts with probability
min(1, prior ratio x (g'/g)^beta); the proposal's sd per DOF is ``step`` x the particle
cloud's sd of that DOF (capped by the transition's sd), adapted between sweeps towards an
acceptance rate of ~0.3 (an adaptive SMC-sampler kernel: its scale is a function of the
population, not of the moved particle, so each move is a valid Metropolis kernel).

* Kinematic prior (``priors.kinematic``): every DOF moves: pelvis (x, y, z), torso (lean,
  roll, heading), each leg (thigh angle, hip front/up, knee, ankle side/front).
* Walker priors: the free 3D DOFs of (3.17) (torso lean, roll and heading; each leg's hip
  front/up, knee, ankle side/front; on a frame with a heel strike the heading also turns
  the walker's plane about the stance contact, as the prior does), the new stance foot's
  horizontal placement on heel-strike frames (``WalkerPrior.origin_sd``) and the walker's angles
  (``WalkerPrior.angle_sd``: the walker's phase); the walker's velocities and controls are
  not moved. Fallen walkers are never moved.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable

import numpy as np

from problems.track.laplace import laplace_move, refine
from problems.track.priors.body_pose import plane_axes
from problems.track.priors.state import DOF, KinematicState, WalkerState
from problems.track.priors.step_turn import strike_heading

TARGET_ACCEPTANCE = 0.3
LAPLACE_ITERATIONS = 3
"""Gauss-Newton steps refining the Laplace move's linearisation point (kinematic prior)."""
_LEG = ("hip_front", "hip_up", "knee", "ankle_side", "ankle_front")
BLOCKS_PSI = (("torso_side", "torso_front", "torso_up"),) + tuple(
    tuple(f"{s}_{d}" for d in _LEG) for s in "lr")


@dataclass(frozen=True)
class Transition:
    """(3.17) for the current frame of N particles, one vector of D DOFs each: mean ``base``
    (N, D), sd ``scale`` (N, D) (0: deterministic, never moved), limits (N, D)."""

    base: np.ndarray
    scale: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def log_density(self, value: np.ndarray, columns: np.ndarray) -> np.ndarray:
        """(N,) log p of ``value`` (N, len(columns)) in those columns, up to the history's constant."""
        b, s = self.base[:, columns], self.scale[:, columns]
        inside = np.all((value >= self.lower[:, columns]) & (value <= self.upper[:, columns]), axis=1)
        z = np.where(s > 0, (value - b) / np.where(s > 0, s, 1.0), 0.0)
        return np.where(inside, -0.5 * np.sum(z * z, axis=1), -np.inf)


def transition(arrays: dict[str, np.ndarray], value: np.ndarray, previous: np.ndarray, dt: float) -> Transition:
    """(3.17) of one frame from ``dofs3d.DofSet.arrays``-like parameters (broadcast to (N, D))
    and the two previous values ``value`` = psi_{t-1}, ``previous`` = psi_{t-2} (N, D)."""
    velocity = (value - previous) / dt
    base = value + dt * arrays["alpha"] * velocity + dt * dt * arrays["k"] * (arrays["rest"] - value)
    shape = base.shape
    return Transition(base, np.broadcast_to(dt * dt * arrays["sigma"], shape).copy(),
                      np.broadcast_to(arrays["lower"], shape).copy(), np.broadcast_to(arrays["upper"], shape).copy())


def metropolis(value: np.ndarray, blocks: tuple[np.ndarray, ...], trans: Transition, movable: np.ndarray,
               log_g: np.ndarray, beta: float, evaluate: Callable[[np.ndarray], np.ndarray], n_sweeps: int,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """``n_sweeps`` sweeps of block random-walk Metropolis on ``value`` (N, D) targeting
    p(value | history) g(value)^beta; ``evaluate(value) -> log g`` (N,); ``movable`` (N, D)
    masks DOFs a particle may move. Returns (value, log_g, mean acceptance)."""
    value, log_g = value.copy(), log_g.copy()
    prior_lp = trans.log_density(value, np.arange(value.shape[1]))
    step = 1.0
    accepted = []
    for _ in range(n_sweeps):
        for cols in blocks:
            sd = np.clip(value[:, cols].std(axis=0), 1e-6, np.maximum(trans.scale[:, cols].max(axis=0), 1e-6))
            mask = movable[:, cols] & (trans.scale[:, cols] > 0)
            proposal = value.copy()
            proposal[:, cols] = value[:, cols] + np.where(mask, step * sd * rng.standard_normal((len(value), len(cols))), 0.0)
            new_lp = trans.log_density(proposal, np.arange(value.shape[1]))
            ok = np.isfinite(new_lp) & mask.any(axis=1)
            new_g = np.full(len(value), -np.inf)
            if ok.any():
                new_g[ok] = evaluate(proposal[ok], ok)
            with np.errstate(invalid="ignore"):
                log_ratio = new_lp - prior_lp + beta * (new_g - log_g)
            accept = ok & np.isfinite(new_g) & (np.log(rng.random(len(value))) < np.nan_to_num(log_ratio, nan=-np.inf))
            value[accept], log_g[accept], prior_lp[accept] = proposal[accept], new_g[accept], new_lp[accept]
            rate = float(accept[mask.any(axis=1)].mean()) if mask.any() else 0.0
            accepted.append(rate)
            step *= float(np.exp(rate - TARGET_ACCEPTANCE))
    return value, log_g, float(np.mean(accepted)) if accepted else 0.0


class KinematicMoves:
    """Moves of the kinematic prior's state: pelvis (3), thighs (2), 3D DOFs (13)."""

    def __init__(self, prior) -> None:
        self.prior = prior
        self.laplace_acceptance: list[float] = []
        psi_cols = lambda names: np.array([5 + DOF[n] for n in names])  # noqa: E731
        self.blocks = (np.arange(3),) + tuple(psi_cols(b) for b in BLOCKS_PSI[:1]) + tuple(
            np.r_[3 + k, psi_cols(b)] for k, b in enumerate(BLOCKS_PSI[1:]))

    def _arrays(self, n: int) -> dict[str, np.ndarray]:
        parts = self.prior.transition_arrays()  # (3.17) parameters: pelvis, thighs, 3D DOFs
        return {key: np.tile(np.concatenate([p[key] for p in parts]), (n, 1)) for key in parts[0]}

    @staticmethod
    def _flat(state: KinematicState) -> tuple[np.ndarray, np.ndarray]:
        return (np.concatenate([state.pelvis, state.legs, state.psi], axis=1),
                np.concatenate([state.pelvis_prev, state.legs_prev, state.psi_prev], axis=1))

    def __call__(self, before: KinematicState, state: KinematicState, log_g: np.ndarray, beta: float,
                 n_sweeps: int, likelihood: Callable[[np.ndarray, np.ndarray], np.ndarray],
                 rng: np.random.Generator, residuals: Callable | None = None) -> tuple[KinematicState, np.ndarray, float]:
        value, _ = self._flat(state)
        prev, prev2 = self._flat(before)
        trans = transition(self._arrays(state.n), prev, prev2, self.prior.dt)

        def build(v: np.ndarray, rows: np.ndarray | slice = slice(None)) -> KinematicState:
            return dataclasses.replace(state.take(np.arange(state.n)[rows]), pelvis=v[:, :3], legs=v[:, 3:5],
                                       psi=v[:, 5:])

        evaluate = lambda v, rows: likelihood(self.prior.joints(build(v, rows)), rows)  # noqa: E731
        movable = np.ones_like(value, bool)
        if residuals is not None:
            value, log_g = self._laplace(value, trans, movable, log_g, beta, evaluate, build, likelihood, residuals, rng)
        value, log_g, rate = metropolis(value, self.blocks, trans, movable, log_g, beta, evaluate, n_sweeps, rng)
        return build(value), log_g, rate

    def _laplace(self, value, trans, movable, log_g, beta, evaluate, build, likelihood, residuals, rng):
        """``laplace.laplace_move`` linearised at the cloud's mean refined by Gauss-Newton
        steps on the mean history's tempered target (one Jacobian for all: the kinematic
        body's joints depend on the DOF values only)."""
        cols = np.arange(value.shape[1])
        res = lambda v, rows: residuals(self.prior.joints(build(v, rows)), rows)  # noqa: E731
        base, scale = trans.base.mean(axis=0), trans.scale.mean(axis=0)
        mask = movable[0] & (scale > 0)

        def log_target(v: np.ndarray) -> float:
            inside = np.all((v >= trans.lower[0]) & (v <= trans.upper[0]))
            z = np.where(mask, (v - base) / np.where(mask, scale, 1.0), 0.0)
            lik = likelihood(self.prior.joints(build(v[None], np.array([0]))), np.array([0]))[0]
            return float(-0.5 * z @ z + beta * lik) if inside else -np.inf

        z = refine(value.mean(axis=0), base, scale, mask, beta, res, log_target, 0, LAPLACE_ITERATIONS)
        value, log_g, rate = laplace_move(value, trans.base, trans.scale, movable,
                                          lambda v: trans.log_density(v, cols), log_g, beta, evaluate, res,
                                          np.tile(z, (len(value), 1)), True, rng)
        self.laplace_acceptance.append(rate)
        return value, log_g


class WalkerMoves:
    """Moves of a walker prior's free 3D DOFs, its stance origin and its angles (module doc)."""

    def __init__(self, prior) -> None:
        self.prior = prior
        self.laplace_acceptance: list[float] = []
        d, nq = len(DOF), prior.stepper.n_q
        self.blocks = (tuple(np.array([DOF[n] for n in b]) for b in BLOCKS_PSI)
                       + (d + np.arange(2), d + 2 + np.arange(nq)))

    def __call__(self, before: WalkerState, state: WalkerState, log_g: np.ndarray, beta: float, n_sweeps: int,
                 likelihood: Callable[[np.ndarray, np.ndarray], np.ndarray],
                 rng: np.random.Generator, residuals: Callable | None = None) -> tuple[WalkerState, np.ndarray, float]:
        """Moves of the vector [psi (13), origin drift x, y, walker angles (n_q)]: the
        origin's drift only with the prior's ``origin_sd`` > 0 and only on a particle's
        heel-strike frame (N(0, origin_sd^2) per coordinate: the new stance foot's
        placement; between strikes the stance foot stays put), the angles only with
        ``angle_sd`` > 0 (N(x - angle_drift, angle_sd^2);
        the 3D DOFs' (3.17) rows were set from the walker before that displacement, so their
        density does not change when the angles move). On a frame with a heel strike the
        heading DOF (torso_up) also sets the walker's plane, which turns about the stance
        contact (``WalkerPrior.step``): moving it turns the plane and moves the origin with
        it, so the walker's direction of travel is re-anchored at every step."""
        n, d, nq = state.n, len(DOF), self.prior.stepper.n_q
        walker_x = state.x.copy()
        walker_x[:, :nq] -= state.angle_drift  # the walker's angles before this frame's diffusion
        arrays = self.prior.couple_torso(self.prior.dof_arrays(walker_x, state.stance_left, state.stride_time),
                                         before.heading)
        trans = transition(arrays, before.psi, before.psi_prev, self.prior.dt)
        fixed = ~self.prior.free  # set by the walker: no (3.17) density, never moved
        trans.base[:, fixed], trans.scale[:, fixed] = 0.0, 0.0
        trans.lower[:, fixed], trans.upper[:, fixed] = -np.inf, np.inf
        origin_sd = float(getattr(self.prior, "origin_sd", 0.0))
        angle_sd = float(getattr(self.prior, "angle_sd", 0.0))
        extra_base = np.concatenate([np.zeros((n, 2)), walker_x[:, :nq]], axis=1)
        contact = self.prior.stepper.contact_x(walker_x)[:, None]
        forward_old = plane_axes(before.heading, self.prior.slope)[:, :, 0]
        origin_pre = state.origin - contact * (forward_old - plane_axes(state.heading, self.prior.slope)[:, :, 0])
        origin_pre[:, :2] -= state.drift  # the origin before this frame's turn and drift
        struck = ~np.isclose(state.stride_time, before.stride_time + self.prior.dt)
        axes_old = plane_axes(before.heading, self.prior.slope)
        shift = np.einsum("nk,nk->n", origin_pre - before.origin, forward_old)  # the walker's step (m), struck rows
        gain = float(getattr(self.prior, "step_turn", 0.0))
        # the origin's drift is the new stance foot's placement: drawn (and moved) on a heel-strike frame only
        extra_sd = np.concatenate([np.where(struck, origin_sd, 0.0)[:, None] * np.ones((1, 2)),
                                   np.full((n, nq), angle_sd)], axis=1)
        trans = Transition(np.concatenate([trans.base, extra_base], axis=1),
                           np.concatenate([trans.scale, extra_sd], axis=1),
                           np.concatenate([trans.lower, np.full((n, 2 + nq), -np.inf)], axis=1),
                           np.concatenate([trans.upper, np.full((n, 2 + nq), np.inf)], axis=1))
        movable = np.concatenate([np.tile(self.prior.free, (n, 1)), extra_sd > 0], axis=1)
        movable &= ~state.fallen[:, None]

        def build(v: np.ndarray, rows: np.ndarray) -> WalkerState:
            sub = state.take(rows)
            x = sub.x.copy()
            x[:, :nq] = v[:, d + 2:]
            psi = v[:, :d].copy()
            psi[:, fixed] = self.prior.walker_dof_values(x, sub.stance_left)[:, fixed]
            up = strike_heading(psi[:, DOF["torso_up"]], v[:, d:d + 2], shift[rows], axes_old[rows], gain)
            heading = np.where(struck[rows], up, sub.heading)
            origin = origin_pre[rows] + contact[rows] * (
                forward_old[rows] - plane_axes(heading, self.prior.slope)[:, :, 0])
            origin[:, :2] += v[:, d:d + 2]
            placement = np.where(struck[rows, None], v[:, d:d + 2], sub.placement)
            return dataclasses.replace(sub, psi=psi, origin=origin, x=x, heading=heading, drift=v[:, d:d + 2],
                                       angle_drift=v[:, d + 2:] - extra_base[rows, 2:], placement=placement)

        def evaluate(v: np.ndarray, rows: np.ndarray) -> np.ndarray:
            sub = build(v, np.nonzero(rows)[0])
            log_g = likelihood(self.prior.joints(sub), rows)
            if angle_sd > 0:  # the angle diffusion is truncated to states the walker can reach
                log_g = np.where(self.prior.stepper.past_strike(sub.x, sub.active), -np.inf, log_g)
            return log_g

        value = np.concatenate([state.psi, state.drift, state.x[:, :nq]], axis=1)
        if residuals is not None:  # linearised per particle (its walker sets the joints)
            def res(v: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                return residuals(self.prior.joints(build(v, rows)), rows)

            upright = ~state.fallen
            centre = value[upright].mean(axis=0) if upright.any() else value.mean(axis=0)
            points = np.tile(centre, (n, 1))
            points[:, d:] = extra_base  # each walker's own origin and angles before this frame's diffusion
            value, log_g, lap = laplace_move(value, trans.base, trans.scale, movable,
                                             lambda v: trans.log_density(v, np.arange(v.shape[1])), log_g, beta,
                                             evaluate, res, points, False, rng)
            self.laplace_acceptance.append(lap)
        value, log_g, rate = metropolis(value, self.blocks, trans, movable, log_g, beta, evaluate, n_sweeps, rng)
        return build(value, np.arange(n)), log_g, rate


def moves_for(prior) -> KinematicMoves | WalkerMoves:
    """The Metropolis moves of ``prior`` (kinematic or walker)."""
    return KinematicMoves(prior) if hasattr(prior, "transition_arrays") else WalkerMoves(prior)


PLACEMENT_STEP_M = 0.03
"""Initial sd (m) of the placement moves' random walk (adapted towards ``TARGET_ACCEPTANCE``)."""


@dataclass(frozen=True)
class StanceHistory:
    """World joints (N, L, J, 3) m of each particle's earlier frames of its current stance,
    most recent first (slot k holds frame t - 1 - k), valid in the slots k < ``count`` (N,);
    a stance longer than L frames (``count`` > L) is not moved any more (its early frames
    have left the buffer)."""

    joints: np.ndarray
    count: np.ndarray

    @classmethod
    def empty(cls, n: int, length: int, n_joints: int) -> "StanceHistory":
        return cls(np.zeros((n, length, n_joints, 3)), np.zeros(n, dtype=int))

    @property
    def length(self) -> int:
        return int(self.joints.shape[1])

    def take(self, indices: np.ndarray) -> "StanceHistory":
        return StanceHistory(self.joints[indices], self.count[indices])

    def advance(self, previous: np.ndarray, new_stance: np.ndarray) -> "StanceHistory":
        """The history one frame later: ``previous`` (N, J, 3) (the last frame's joints) in slot
        0; particles flagged in ``new_stance`` (N,) started a stance on the new frame (count 0)."""
        joints = np.concatenate([previous[:, None], self.joints[:, :-1]], axis=1)
        return StanceHistory(joints, np.where(new_stance, 0, self.count + 1))


class PlacementMoves:
    """Metropolis moves of each walker's current stance placement over the whole stance so far.

    Between heel strikes a walker's stance foot is fixed in the world (``WalkerPrior.step``):
    the stance's horizontal placement ``WalkerState.placement`` d ~ N(0, origin_sd^2 I) is
    drawn at its heel strike and every joint of every frame of the stance moves rigidly with
    it (the walker's dynamics and the 3D DOFs do not depend on it). Given one frame, a foot
    placement along a side camera's viewing ray is poorly observed (2 px of keypoint noise
    is ~0.2 m of depth at 8 m), but a stance of 15-30 frames observes it well; moving it at
    the strike frame only would leave the filter with a static parameter it cannot correct.
    This kernel moves d at any frame t of the stance, with the rest of each particle's path
    held: target p(d) prod_{s = strike}^{t-1} g_s(J_s + d - d_old) g_t(J_t + d - d_old)^beta
    (the tempered path posterior; an MCMC move on the path space, the resample-move sampler of
    Gilks & Berzuini 2001, so the set stays properly weighted). The earlier frames' joints
    come from ``StanceHistory``; the genealogy keeps the joints recorded at each frame, and
    ``pipeline.track`` carries each stance's final placement back over its frames. Gaussian
    random walk on d (sd adapted between sweeps on the population's acceptance rate)."""

    def __init__(self, prior, likelihood_at: Callable[[int, np.ndarray], np.ndarray]) -> None:
        self.prior = prior
        self.likelihood_at = likelihood_at
        self.acceptance: list[float] = []

    def __call__(self, frame: int, state: WalkerState, joints: np.ndarray, history: StanceHistory,
                 log_g: np.ndarray, beta: float, n_sweeps: int, rng: np.random.Generator
                 ) -> tuple[WalkerState, np.ndarray, StanceHistory, np.ndarray]:
        """(state, joints (N, J, 3), history, log_g) after ``n_sweeps`` sweeps."""
        sd = float(getattr(self.prior, "origin_sd", 0.0))
        rows = np.nonzero(~state.fallen & (history.count <= history.length))[0]
        if sd <= 0 or not rows.size or n_sweeps <= 0:
            return state, joints, history, log_g
        count = history.count[rows]

        def past(hist: StanceHistory, delta: np.ndarray) -> np.ndarray:  # the stance's earlier frames' log g
            total = np.zeros(len(rows))
            for k in range(int(count.max(initial=0))):
                sel = count > k
                total[sel] += self.likelihood_at(frame - 1 - k, hist.joints[rows[sel], k] + delta[sel, None])
            return total

        zeros = np.zeros((len(rows), 3))
        d, before = state.placement[rows].copy(), past(history, zeros)
        offset = np.zeros((len(rows), 3))  # accepted displacement of each moved particle
        g = log_g[rows].copy()
        step, rates = min(sd, PLACEMENT_STEP_M), []
        for _ in range(n_sweeps):
            delta = np.zeros((len(rows), 3))
            delta[:, :2] = step * rng.standard_normal((len(rows), 2))
            new_d = d + delta[:, :2]
            new_past = past(history, delta)  # history holds the accepted placements
            new_g = self.likelihood_at(frame, joints[rows] + offset[:, None] + delta[:, None])
            with np.errstate(invalid="ignore"):
                log_r = (-0.5 * (np.sum(new_d ** 2, axis=1) - np.sum(d ** 2, axis=1)) / sd ** 2
                         + new_past - before + beta * (new_g - g))
            ok = np.isfinite(new_g) & np.isfinite(new_past)
            accept = ok & (np.log(rng.random(len(rows))) < np.nan_to_num(log_r, nan=-np.inf))
            d[accept], g[accept], before[accept] = new_d[accept], new_g[accept], new_past[accept]
            offset[accept] += delta[accept]
            history = self._shift_history(history, rows[accept], delta[accept], count[accept])
            rate = float(accept.mean())
            rates.append(rate)
            step *= float(np.exp(rate - TARGET_ACCEPTANCE))
        self.acceptance.append(float(np.mean(rates)))
        joints = joints.copy()
        joints[rows] += offset[:, None]
        origin, placement, drift, log_g = state.origin.copy(), state.placement.copy(), state.drift.copy(), log_g.copy()
        origin[rows] += offset
        placement[rows] = d
        strike = count == 0  # the stance began on this frame: its placement is this frame's drift
        drift[rows[strike]] += offset[strike, :2]
        log_g[rows] = g
        return dataclasses.replace(state, origin=origin, placement=placement, drift=drift), joints, history, log_g

    @staticmethod
    def _shift_history(history: StanceHistory, rows: np.ndarray, delta: np.ndarray, count: np.ndarray) -> StanceHistory:
        if not rows.size:
            return history
        joints = history.joints.copy()
        valid = np.arange(history.length)[None, :] < count[:, None]  # (M, L)
        joints[rows] += np.where(valid[:, :, None, None], delta[:, None, None, :], 0.0)
        return StanceHistory(joints, history.count)
