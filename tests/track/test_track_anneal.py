"""The engine's annealed update (``smc.Annealing``: tempered likelihood, resampling and
Metropolis moves per stage) against the exact Kalman filter, on the linear-Gaussian model
of ``test_track_smc`` with a sharp observation (the regime the moves are for).

The model's ``move`` is random-walk Metropolis on x_t targeting N(x_t; F x_{t-1}, Q)
g_t(x_t)^beta, the history x_{t-1} kept in the state: if the sampler step were not exact
(a wrong ratio, moves at the wrong temperature, a reweighting after instead of before the
move), the filtering means or the evidence would be biased. Statistics as in
``test_track_smc`` (Bonferroni t-test of the means over 20 runs; E[p_hat / p] = 1 within
4 standard errors over 100 runs; both hold with probability >= 99 % for a correct filter).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy import stats

from problems.track.interfaces import ArrayState
from problems.track.smc import Annealing, SMCConfig, run_smc

F = np.array([[1.0, 0.1], [0.0, 0.95]])
Q = np.diag([0.01, 0.05])
R_OBS = 0.002  # observation sd 0.045: much sharper than the one-step prior (sd 0.1)
M0 = np.array([0.0, 1.0])
P0 = np.diag([0.5, 0.5])
Q_INV = np.linalg.inv(Q)


def simulate(n_frames: int, rng: np.random.Generator) -> np.ndarray:
    x = rng.multivariate_normal(M0, P0)
    ys = []
    for t in range(n_frames):
        if t > 0:
            x = F @ x + rng.multivariate_normal(np.zeros(2), Q)
        ys.append(float(x[0]) + rng.normal(0.0, np.sqrt(R_OBS)))
    return np.asarray(ys)


def kalman(ys: np.ndarray) -> tuple[np.ndarray, float]:
    m, p, loglik, means = M0.copy(), P0.copy(), 0.0, []
    for t, y in enumerate(ys):
        if t > 0:
            m, p = F @ m, F @ p @ F.T + Q
        s = p[0, 0] + R_OBS
        gain = p[:, 0] / s
        v = y - m[0]
        loglik += -0.5 * (v * v / s + np.log(2 * np.pi * s))
        m, p = m + gain * v, p - np.outer(gain, gain) * s
        means.append(m)
    return np.asarray(means), loglik


@dataclass(frozen=True)
class LinearGaussian:
    """State rows [x_t (2), x_{t-1} (2)]; bootstrap propagation plus Metropolis moves."""

    ys: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.ys)

    def initial(self, n: int, rng: np.random.Generator) -> ArrayState:
        x = rng.multivariate_normal(M0, P0, size=n)
        return ArrayState(np.concatenate([x, np.full((n, 2), np.nan)], axis=1))

    def propagate(self, state: ArrayState, frame: int, rng: np.random.Generator) -> ArrayState:
        x = state.x[:, :2]
        return ArrayState(np.concatenate([x @ F.T + rng.multivariate_normal(np.zeros(2), Q, size=state.n), x], axis=1))

    def _log_g(self, frame: int, x: np.ndarray) -> np.ndarray:
        v = self.ys[frame] - x[:, 0]
        return -0.5 * (v * v / R_OBS + np.log(2 * np.pi * R_OBS))

    def observe(self, frame: int, state: ArrayState) -> tuple[np.ndarray, np.ndarray]:
        return self._log_g(frame, state.x), state.x[:, :2]

    def move(self, frame, state, log_g, beta, n_moves, rng):
        if frame == 0:
            return state, log_g
        x, prev = state.x[:, :2].copy(), state.x[:, 2:]
        mean = prev @ F.T

        def log_prior(v: np.ndarray) -> np.ndarray:
            d = v - mean
            return -0.5 * np.einsum("ni,ij,nj->n", d, Q_INV, d)

        lp = log_prior(x)
        for _ in range(n_moves):
            proposal = x + 0.5 * x.std(axis=0) * rng.standard_normal(x.shape)
            new_lp, new_g = log_prior(proposal), self._log_g(frame, proposal)
            accept = np.log(rng.random(len(x))) < new_lp - lp + beta * (new_g - log_g)
            x[accept], lp[accept], log_g = proposal[accept], new_lp[accept], np.where(accept, new_g, log_g)
        return ArrayState(np.concatenate([x, prev], axis=1)), log_g


CONFIG = SMCConfig(n_particles=200, ess_fraction=0.5, annealing=Annealing(ess_fraction=0.5, moves=2, max_stages=12))


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray, float]:
    ys = simulate(30, np.random.default_rng(0))
    return (ys, *kalman(ys))


@pytest.mark.slow
def test_annealed_means_match_kalman(data) -> None:
    ys, km, _ = data
    runs = 20
    results = [run_smc(LinearGaussian(ys), CONFIG, np.random.default_rng(seed)) for seed in range(runs)]
    errors = np.array([r.means - km for r in results])
    t_stat = errors.mean(axis=0) / (errors.std(axis=0, ddof=1) / np.sqrt(runs))
    t_crit = stats.t.ppf(1 - 0.01 / (2 * t_stat.size), df=runs - 1)
    assert np.abs(t_stat).max() < t_crit, (np.abs(t_stat).max(), t_crit)
    assert all(r.stages.max() > 1 for r in results)  # the likelihood is sharp enough to need stages


@pytest.mark.slow
def test_annealed_evidence_unbiased(data) -> None:
    ys, _, exact = data
    runs = 100
    diff = np.array([run_smc(LinearGaussian(ys), CONFIG, np.random.default_rng(500 + s)).log_likelihood - exact
                     for s in range(runs)])
    ratio = np.exp(diff)
    assert diff.var() < 1.0, diff.var()
    assert abs(ratio.mean() - 1.0) < 4 * ratio.std(ddof=1) / np.sqrt(runs), (ratio.mean(), ratio.std(), diff.var())


def test_annealed_update_keeps_more_particles_than_plain(data) -> None:
    ys, _, _ = data
    plain = run_smc(LinearGaussian(ys), SMCConfig(n_particles=200, ess_fraction=0.5), np.random.default_rng(0))
    annealed = run_smc(LinearGaussian(ys), CONFIG, np.random.default_rng(0))
    assert np.median(annealed.ess[1:]) > 2 * np.median(plain.ess[1:]), (np.median(annealed.ess), np.median(plain.ess))
