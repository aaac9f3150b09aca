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
class SMCConfig:
    """Particle count, resampling threshold N_eff < ess_fraction * N, scheme, look-ahead."""

    n_particles: int = 5000
    ess_fraction: float = 0.1
    scheme: Resampler = field(default_factory=Systematic)
    lookahead: LookAhead | None = None
    prune_every: int = 10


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
        self.out: dict[str, list] = {"means": [], "ess": [], "log_evidence": [], "resampled": []}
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
        self.out["ess"].append(1.0 / np.dot(w, w))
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

    def run(self) -> SMCResult:
        n = self.config.n_particles
        state = self.model.initial(n, self.rng)
        log_g, record = self._observe(0, state)
        log_w = log_g - np.log(n)
        self._commit(log_w, record, first=True)
        if self.progress is not None:
            self.progress(0, self.out["ess"][-1])
        for frame in range(1, self.model.n_frames):
            state, log_w = self._maybe_resample(state, log_w, frame)
            state = self._propagate(state, frame)
            log_g, record = self._observe(frame, state)
            log_w = log_w + log_g
            self._commit(log_w, record, first=False)
            if self.progress is not None:
                self.progress(frame, self.out["ess"][-1])
        best = int(np.argmax(log_w))
        map_path = self.genealogy.trace(int(self.rows[best]))
        return SMCResult(
            means=np.asarray(self.out["means"]), ess=np.asarray(self.out["ess"]),
            log_evidence=np.asarray(self.out["log_evidence"]),
            resampled=np.asarray(self.out["resampled"]), map_path=map_path,
            timings=dict(self.timings), n_particles=n)


def run_smc(model: SMCModel, config: SMCConfig, rng: np.random.Generator,
            progress: Callable[[int, float], None] | None = None) -> SMCResult:
    """Filter ``model`` over its frames; ``progress(frame, ess)`` is called after each frame."""
    if config.n_particles < 1 or not 0.0 <= config.ess_fraction <= 1.0:
        raise ValueError("need n_particles >= 1 and 0 <= ess_fraction <= 1")
    return _Run(model, config, rng, progress).run()
