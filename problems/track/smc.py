"""Sequential Monte Carlo engine: weighted particles, ESS-triggered and look-ahead resampling.

The filter holds N particles with unnormalised log-weights log W; sum_j W_j estimates the
evidence p(O_0..O_t) (W_j = 1/N at the start), and W / sum W are the filtering weights.
Each frame t: (maybe) resample S_{t-1}, propagate it to t with the prior, weight by
p(O_t | s_t).

Resampling without look-ahead: when N_eff = 1 / sum w_{t-1}^2 < ess_fraction * N, draw N
ancestors from w_{t-1} (the scheme of ``resampling``); new weights all sum(W) / N.

Look-ahead resampling (thesis ch. 3.4, (3.24)-(3.25)), LookAhead(tau, gamma): from S_{t-1}
the model is simulated over frames t .. t + tau (an auxiliary simulation with its own
noise) and weighted, w_{t:t+tau} proportional to w_{t-1} prod_l p(O_l | s_l). When
N_eff (3.25) of w_{t:t+tau} is below the threshold, S_{t-1} is resampled from the mixture
q = (1 - gamma) w_{t-1} + gamma w_{t:t+tau}, each copy of particle j weighted
W_{t-1,j} / (N q_j): E[sum of new weights | everything so far] = sum W_{t-1}, so the set
stays properly weighted and the evidence estimate unbiased. The filter then propagates
S_{t-1} to t with fresh noise; the look-ahead trajectories are discarded.

Why a separate simulation: reusing the look-ahead trajectories as the filter's particles
when no resampling is triggered (and re-simulating only when it is) would keep a
simulation depending on whether it looked good, a selection that biases the evidence
(measured: E[p_hat / p] = 0.72 on the linear-Gaussian test model) and the posterior.
The price is tau + 1 extra frames of prior and likelihood per frame with the thesis's
trigger (``trigger="lookahead"``); ``trigger="current"`` decides on N_eff of w_{t-1} and
simulates the look-ahead only when resampling, at the price of a different trigger.

Annealed (tempered) update, Annealing(ess_fraction, moves, max_stages), for models with a
``move`` (an SMC sampler step, Del Moral, Doucet & Jasra 2006; Deutscher's annealed particle
filter made exact): frame t's likelihood g_t enters in stages, w <- w g_t^(b_k - b_{k-1}) with
0 = b_0 < b_1 < ... < b_K = 1, each increment the largest keeping N_eff >= ess_fraction x
N_eff before it (bisection); after each stage below 1 the set is resampled and every particle
takes ``moves`` MCMC moves that leave p(s_t | s_{t-1}) g_t(s_t)^b_k invariant (the model's
``move``: Metropolis on the frame's state, the history fixed). Reweighting before moving and
moves invariant for the current tempered target keep the set properly weighted for the
filtering distribution and the evidence estimate unbiased; at b = 1 the set is resampled
and moved once more when N_eff < ess_fraction x N. The moves are what lets a 30+-DOF
particle set follow a likelihood much sharper than the prior's one-frame spread.

Per-frame estimates (weighted mean of the model's record, ESS, evidence) use the weights
of that frame before its own resampling. The MAP path is the record path of the particle
with the largest final weight, traced back through its ancestors (``genealogy``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np
from scipy.special import logsumexp

from problems.track.genealogy import Genealogy
from problems.track.interfaces import ParticleState
from problems.track.resampling import Resampler, Systematic


class SMCModel(Protocol):
    """A state-space model as the engine sees it (frames 0 .. n_frames - 1)."""

    n_frames: int

    def initial(self, n: int, rng: np.random.Generator) -> ParticleState:
        """n samples of the state at frame 0 (before frame 0's observation)."""
        ...

    def propagate(self, state: ParticleState, frame: int, rng: np.random.Generator) -> ParticleState:
        """Sample the states at ``frame`` given those at ``frame - 1``."""
        ...

    def observe(self, frame: int, state: ParticleState) -> tuple[np.ndarray, np.ndarray]:
        """(log p(O_frame | s) (N,), record (N, ...)): the record is what the result keeps
        per frame (weighted mean, MAP path), e.g. the world joints (N, J, 3)."""
        ...


@dataclass(frozen=True)
class LookAhead:
    """Look-ahead resampling (3.24): tau frames beyond the first, trust gamma in (0, 1]."""

    tau: int = 3
    gamma: float = 0.9
    trigger: str = "lookahead"

    def __post_init__(self) -> None:
        if self.tau < 0 or not 0.0 < self.gamma <= 1.0 or self.trigger not in ("lookahead", "current"):
            raise ValueError("look-ahead needs tau >= 0, 0 < gamma <= 1, trigger 'lookahead' or 'current'")


@dataclass(frozen=True)
class Annealing:
    """Tempered update of each frame's likelihood (module doc): each stage keeps N_eff >=
    ``ess_fraction`` x the N_eff before it; ``moves`` MCMC moves per stage; at most
    ``max_stages`` stages (the last takes what is left of the likelihood)."""

    ess_fraction: float = 0.5
    moves: int = 2
    max_stages: int = 12

    def __post_init__(self) -> None:
        if not 0.0 < self.ess_fraction < 1.0 or self.moves < 0 or self.max_stages < 1:
            raise ValueError("annealing needs 0 < ess_fraction < 1, moves >= 0, max_stages >= 1")


class MovableModel(SMCModel, Protocol):
    """A model with MCMC moves for the annealed update."""

    def move(self, frame: int, state: ParticleState, log_g: np.ndarray, beta: float, n_moves: int,
             rng: np.random.Generator) -> tuple[ParticleState, np.ndarray]:
        """``n_moves`` MCMC moves of each particle's frame-``frame`` state leaving
        p(s_t | s_{t-1}) g_t(s_t)^beta invariant; returns the moved states and their full
        log g_t (N,) (``log_g``: those of the given states)."""
        ...


@dataclass(frozen=True)
class SMCConfig:
    """Particle count, resampling threshold N_eff < ess_fraction * N, scheme, look-ahead,
    annealed update (used when the model has ``move``)."""

    n_particles: int = 5000
    ess_fraction: float = 0.1
    scheme: Resampler = field(default_factory=Systematic)
    lookahead: LookAhead | None = None
    prune_every: int = 10
    annealing: Annealing | None = None


@dataclass(frozen=True)
class SMCResult:
    """Per-frame filter output.

    means: (T, ...) weighted means of the records; ess: (T,) effective sample size of each
    frame's weights; log_evidence: (T,) cumulative log p_hat(O_0..O_t); resampled: (T,)
    whether frame t's set was resampled; map_path: (T, ...) records of the MAP particle;
    timings: seconds spent in the prior (propagate), the likelihood (observe) and
    resampling (``lookahead``: the part of prior + likelihood spent in look-ahead
    simulations), and the number of frames simulated (``simulated_frames``, > T with look-ahead).
    """

    means: np.ndarray
    ess: np.ndarray
    log_evidence: np.ndarray
    resampled: np.ndarray
    map_path: np.ndarray
    timings: dict[str, float]
    n_particles: int
    stages: np.ndarray | None = None
    """(T,) annealing stages per frame (None without annealing)."""

    @property
    def log_likelihood(self) -> float:
        """log of the unbiased evidence estimate p_hat(O_0 .. O_{T-1})."""
        return float(self.log_evidence[-1])


def normalised(log_w: np.ndarray) -> np.ndarray:
    """Weights exp(log_w) / sum exp(log_w), computed stably (log-sum-exp)."""
    w = np.exp(log_w - log_w.max())
    return w / w.sum()


def effective_sample_size(log_w: np.ndarray) -> float:
    """N_eff = 1 / sum w_j^2 (3.25) of normalised weights."""
    w = normalised(log_w)
    return float(1.0 / np.dot(w, w))


class _Run:
    """One filter run; the mutable bookkeeping lives here, never at module level."""

    def __init__(self, model: SMCModel, config: SMCConfig, rng: np.random.Generator,
                 progress: Callable[[int, float], None] | None) -> None:
        self.model, self.config, self.rng, self.progress = model, config, rng, progress
        self.genealogy = Genealogy()
        self.rows = np.arange(config.n_particles)  # genealogy rows of the current particles
        self.out: dict[str, list] = {"means": [], "ess": [], "log_evidence": [], "resampled": [], "stages": []}
        self.timings = {"prior": 0.0, "likelihood": 0.0, "resampling": 0.0, "lookahead": 0.0,
                        "simulated_frames": 0.0}

    def _propagate(self, state: ParticleState, frame: int) -> ParticleState:
        start = time.perf_counter()
        new = self.model.propagate(state, frame, self.rng)
        self.timings["prior"] += time.perf_counter() - start
        return new

    def _observe(self, frame: int, state: ParticleState) -> tuple[np.ndarray, np.ndarray]:
        start = time.perf_counter()
        log_g, record = self.model.observe(frame, state)
        self.timings["likelihood"] += time.perf_counter() - start
        self.timings["simulated_frames"] += 1
        log_g = np.asarray(log_g, dtype=float)
        if log_g.shape != (self.config.n_particles,):
            raise ValueError(f"observe returned log-likelihoods of shape {log_g.shape}, "
                             f"expected ({self.config.n_particles},)")
        return np.where(np.isnan(log_g), -np.inf, log_g), record

    def _commit(self, log_w: np.ndarray, record: np.ndarray, first: bool) -> None:
        """Record frame estimates and ancestry (parents: the rows of the resampled set)."""
        if not np.isfinite(log_w).any():
            raise FloatingPointError("all particle weights are zero: the observations are impossible under the prior")
        w = normalised(log_w)
        self.out["means"].append(np.tensordot(w, record.astype(float), axes=1))
        self.out["ess"].append(min(1.0 / np.dot(w, w), float(self.config.n_particles)))  # rounding can pass N
        self.out["log_evidence"].append(float(logsumexp(log_w)))
        self.out["resampled"].append(False)
        self.genealogy.append(record, None if first else self.rows)
        self.rows = np.arange(self.config.n_particles)
        if self.genealogy.n_frames % self.config.prune_every == 0:
            self.rows = self.genealogy.prune(self.rows)[self.rows]

    def _lookahead_weights(self, state: ParticleState, log_w: np.ndarray, frame: int) -> np.ndarray:
        """log w_{t:t+tau} of an auxiliary simulation from S_{t-1} over frames t .. t+tau."""
        start = time.perf_counter()
        last = min(frame + self.config.lookahead.tau, self.model.n_frames - 1)
        for t in range(frame, last + 1):
            state = self._propagate(state, t)
            log_w = log_w + self._observe(t, state)[0]
        self.timings["lookahead"] += time.perf_counter() - start
        return log_w

    def _maybe_resample(self, state: ParticleState, log_w: np.ndarray, frame: int
                        ) -> tuple[ParticleState, np.ndarray]:
        """S_{t-1} before propagating to ``frame``: resampled if N_eff is below threshold."""
        n, lookahead = self.config.n_particles, self.config.lookahead
        threshold = self.config.ess_fraction * n
        if lookahead is None or lookahead.trigger == "current":
            if effective_sample_size(log_w) >= threshold:
                return state, log_w
        if lookahead is None:
            q = normalised(log_w)
        else:
            log_ahead = self._lookahead_weights(state, log_w, frame)
            if lookahead.trigger == "lookahead" and effective_sample_size(log_ahead) >= threshold:
                return state, log_w
            q = (1.0 - lookahead.gamma) * normalised(log_w) + lookahead.gamma * normalised(log_ahead)
        start = time.perf_counter()
        ancestors = self.config.scheme(q, n, self.rng)
        new_log_w = log_w[ancestors] - np.log(n * q[ancestors])
        state = state.take(ancestors)
        self.rows = self.rows[ancestors]
        self.out["resampled"][-1] = True
        self.timings["resampling"] += time.perf_counter() - start
        return state, new_log_w

    def _resample_within(self, state: ParticleState, log_w: np.ndarray, log_g: np.ndarray
                         ) -> tuple[ParticleState, np.ndarray, np.ndarray]:
        """Resample the current set within a frame's annealed update (weights all sum(W) / N),
        carrying each particle's log g along."""
        start = time.perf_counter()
        n = self.config.n_particles
        ancestors = self.config.scheme(normalised(log_w), n, self.rng)
        self.rows = self.rows[ancestors]
        self.timings["resampling"] += time.perf_counter() - start
        return state.take(ancestors), np.full(n, logsumexp(log_w) - np.log(n)), log_g[ancestors]

    def _move(self, frame: int, state: ParticleState, log_g: np.ndarray, beta: float
              ) -> tuple[ParticleState, np.ndarray]:
        start = time.perf_counter()
        state, log_g = self.model.move(frame, state, log_g, beta, self.config.annealing.moves, self.rng)
        self.timings["moves"] += time.perf_counter() - start
        log_g = np.asarray(log_g, dtype=float)
        return state, np.where(np.isnan(log_g), -np.inf, log_g)

    @staticmethod
    def _increment(log_w: np.ndarray, log_g: np.ndarray, most: float, fraction: float) -> float:
        """The largest temperature step d <= ``most`` with N_eff(log_w + d log_g) >=
        ``fraction`` N_eff(log_w) (bisection on d; N_eff falls as d grows)."""
        target = fraction * effective_sample_size(log_w)
        dead = np.isneginf(log_g)
        g = np.where(dead, 0.0, log_g)

        def ess(d: float) -> float:
            return effective_sample_size(np.where(dead, -np.inf, log_w + d * g))

        if ess(most) >= target:
            return most
        lo, hi = 0.0, most
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ess(mid) >= target else (lo, mid)
        return max(lo, 1e-12 * most)

    def _update(self, frame: int, state: ParticleState, log_w: np.ndarray
                ) -> tuple[ParticleState, np.ndarray, np.ndarray]:
        """Weight frame ``frame``'s propagated set by its likelihood: at once, or annealed
        (module doc) when configured and the model can move. Returns (state, log_w, record)."""
        log_g, record = self._observe(frame, state)
        annealing = self.config.annealing
        if annealing is None or not hasattr(self.model, "move"):
            self.out["stages"].append(1)
            return state, log_w + log_g, record
        n = self.config.n_particles
        beta, stages, moved = 0.0, 0, False
        while True:
            stages += 1
            rest = 1.0 - beta
            step = rest if stages >= annealing.max_stages else self._increment(log_w, log_g, rest,
                                                                                annealing.ess_fraction)
            log_w = np.where(np.isneginf(log_g), -np.inf, log_w + step * np.where(np.isneginf(log_g), 0.0, log_g))
            beta = 1.0 if step >= rest - 1e-12 else beta + step
            if beta < 1.0 or effective_sample_size(log_w) < annealing.ess_fraction * n:
                state, log_w, log_g = self._resample_within(state, log_w, log_g)
                if annealing.moves > 0:
                    state, log_g = self._move(frame, state, log_g, beta)
                    moved = True
            if beta >= 1.0:
                break
        self.out["stages"].append(stages)
        if moved:
            record = self._observe(frame, state)[1]
        return state, log_w, record

    def run(self) -> SMCResult:
        n = self.config.n_particles
        if self.config.annealing is not None:
            self.timings["moves"] = 0.0
        state = self.model.initial(n, self.rng)
        state, log_w, record = self._update(0, state, np.full(n, -np.log(n)))
        self._commit(log_w, record, first=True)
        if self.progress is not None:
            self.progress(0, self.out["ess"][-1])
        for frame in range(1, self.model.n_frames):
            state, log_w = self._maybe_resample(state, log_w, frame)
            state = self._propagate(state, frame)
            state, log_w, record = self._update(frame, state, log_w)
            self._commit(log_w, record, first=False)
            if self.progress is not None:
                self.progress(frame, self.out["ess"][-1])
        best = int(np.argmax(log_w))
        map_path = self.genealogy.trace(int(self.rows[best]))
        return SMCResult(
            means=np.asarray(self.out["means"]), ess=np.asarray(self.out["ess"]),
            log_evidence=np.asarray(self.out["log_evidence"]),
            resampled=np.asarray(self.out["resampled"]), map_path=map_path,
            timings=dict(self.timings), n_particles=n,
            stages=None if self.config.annealing is None else np.asarray(self.out["stages"]))


def run_smc(model: SMCModel, config: SMCConfig, rng: np.random.Generator,
            progress: Callable[[int, float], None] | None = None) -> SMCResult:
    """Filter ``model`` over its frames; ``progress(frame, ess)`` is called after each frame."""
    if config.n_particles < 1 or not 0.0 <= config.ess_fraction <= 1.0:
        raise ValueError("need n_particles >= 1 and 0 <= ess_fraction <= 1")
    return _Run(model, config, rng, progress).run()
