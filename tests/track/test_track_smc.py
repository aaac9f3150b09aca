"""The SMC engine against the exact Kalman filter on a linear-Gaussian state-space model.

Model (2D state: position, velocity; position observed with noise):
x_0 ~ N(m0, P0), x_t = F x_{t-1} + N(0, Q), y_t = C x_t + N(0, R).
The Kalman filter below is an independent reference: filtering means and covariances,
and the exact log-likelihood log p(y_0..y_{T-1}).

Statistics (each chosen so that a correct filter passes with probability >= 99 %):
* filtering means: over R independent runs the mean error per step and coordinate,
  divided by its standard error across runs, is ~ t_{R-1} (the O(1/N) bias of the filter
  mean is negligible at N >> R); all T*2 of them must lie within the Bonferroni-corrected
  t quantile of level 1 % in total. As a sanity bound on precision, the error in units of
  the ideal Monte Carlo error sd_kf / sqrt(ESS) must have a mean square over all steps and
  runs < 10: the filter's Monte Carlo variance at most 10 times that of ESS independent
  posterior draws. It exceeds 1 because resampling noise accumulates along the paths, by
  a data-dependent factor (measured 1.9 - 5.1 on three simulated data sets, all schemes);
* log-likelihood: the evidence estimate p_hat is unbiased (Del Moral 2004), so
  E[p_hat / p] = 1 exactly; the mean of exp(loglik_hat - loglik) over R runs must be
  within 4 standard errors of 1. N and T are chosen so Var(loglik_hat) < 0.5 on the fixed
  test data (asserted: a precondition of the statistic, not a property of the filter), where the
  ratio is light-tailed and its standard error is well estimated. As a second, sharper
  check, log p_hat is then close to lognormal with E[log p_hat] = log p - Var/2 (Jensen):
  the mean of loglik_hat - loglik must be within 4 standard errors of -Var/2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy import stats

from problems.track.genealogy import Genealogy
from problems.track.interfaces import ArrayState
from problems.track.resampling import SCHEMES, resampler
from problems.track.smc import LookAhead, SMCConfig, effective_sample_size, normalised, run_smc

F = np.array([[1.0, 0.1], [0.0, 0.95]])
Q = np.diag([0.01, 0.05])
C = np.array([[1.0, 0.0]])
R_OBS = 0.05
M0 = np.array([0.0, 1.0])
P0 = np.diag([0.5, 0.5])


def simulate(n_frames: int, rng: np.random.Generator) -> np.ndarray:
    """(T,) observations of one trajectory of the model."""
    x = rng.multivariate_normal(M0, P0)
    ys = []
    for t in range(n_frames):
        if t > 0:
            x = F @ x + rng.multivariate_normal(np.zeros(2), Q)
        ys.append(float(C[0] @ x) + rng.normal(0.0, np.sqrt(R_OBS)))
    return np.asarray(ys)


def kalman(ys: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Exact filtering means (T, 2), standard deviations (T, 2) and log-likelihood."""
    m, p, loglik, means, sds = M0.copy(), P0.copy(), 0.0, [], []
    for t, y in enumerate(ys):
        if t > 0:
            m, p = F @ m, F @ p @ F.T + Q
        s = float(C[0] @ p @ C[0]) + R_OBS
        gain = p @ C[0] / s
        v = y - float(C[0] @ m)
        loglik += -0.5 * (v * v / s + np.log(2 * np.pi * s))
        m, p = m + gain * v, p - np.outer(gain, gain) * s
        means.append(m)
        sds.append(np.sqrt(np.diag(p)))
    return np.asarray(means), np.asarray(sds), loglik


@dataclass(frozen=True)
class LinearGaussian:
    """The model as an SMC model (bootstrap proposal: propagate with the transition)."""

    ys: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.ys)

    def initial(self, n: int, rng: np.random.Generator) -> ArrayState:
        return ArrayState(rng.multivariate_normal(M0, P0, size=n))

    def propagate(self, state: ArrayState, frame: int, rng: np.random.Generator) -> ArrayState:
        return ArrayState(state.x @ F.T + rng.multivariate_normal(np.zeros(2), Q, size=state.n))

    def observe(self, frame: int, state: ArrayState) -> tuple[np.ndarray, np.ndarray]:
        v = self.ys[frame] - state.x[:, 0]
        return -0.5 * (v * v / R_OBS + np.log(2 * np.pi * R_OBS)), state.x


CONFIGS = {
    "systematic": SMCConfig(n_particles=500, ess_fraction=0.5, scheme=resampler("systematic")),
    "multinomial": SMCConfig(n_particles=500, ess_fraction=0.5, scheme=resampler("multinomial")),
    "lookahead": SMCConfig(n_particles=500, ess_fraction=0.1, lookahead=LookAhead(tau=3, gamma=0.9)),
    "lookahead-current": SMCConfig(n_particles=500, ess_fraction=0.1,
                                   lookahead=LookAhead(tau=3, gamma=0.9, trigger="current")),
}


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    ys = simulate(60, np.random.default_rng(0))
    return (ys, *kalman(ys))


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_filtering_means_match_kalman(data, name: str) -> None:
    ys, km, ks, _ = data
    runs = 20
    errors, z2 = [], []
    for seed in range(runs):
        result = run_smc(LinearGaussian(ys), CONFIGS[name], np.random.default_rng(seed))
        errors.append(result.means - km)
        z2.append(((result.means - km) / (ks / np.sqrt(result.ess[:, None]))) ** 2)
    errors = np.asarray(errors)
    t_stat = errors.mean(axis=0) / (errors.std(axis=0, ddof=1) / np.sqrt(runs))
    t_crit = stats.t.ppf(1 - 0.01 / (2 * t_stat.size), df=runs - 1)
    assert np.abs(t_stat).max() < t_crit, (np.abs(t_stat).max(), t_crit)
    assert np.mean(z2) < 10.0, np.mean(z2)
    assert result.resampled.any() and not result.resampled.all()


@pytest.mark.parametrize("name", ["systematic", pytest.param("lookahead", marks=pytest.mark.slow),
                                  pytest.param("lookahead-current", marks=pytest.mark.slow)])
def test_log_likelihood_unbiased(name: str) -> None:
    ys = simulate(30, np.random.default_rng(1))
    exact = kalman(ys)[2]
    config = SMCConfig(n_particles=300, ess_fraction=CONFIGS[name].ess_fraction,
                       scheme=CONFIGS[name].scheme, lookahead=CONFIGS[name].lookahead)
    runs = 200
    diff = np.array([run_smc(LinearGaussian(ys), config, np.random.default_rng(1000 + s)).log_likelihood - exact
                     for s in range(runs)])
    assert diff.var() < 0.5, diff.var()
    ratio = np.exp(diff)
    assert abs(ratio.mean() - 1.0) < 4 * ratio.std(ddof=1) / np.sqrt(runs), (ratio.mean(), ratio.std())
    assert abs(diff.mean() + diff.var() / 2) < 4 * diff.std(ddof=1) / np.sqrt(runs), (diff.mean(), diff.var())


def offspring_counts(name: str, weights: np.ndarray, draws: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    scheme = resampler(name)
    n = weights.size
    return np.array([np.bincount(scheme(weights, n, rng), minlength=n) for _ in range(draws)])


@pytest.fixture(scope="module")
def counts() -> tuple[np.ndarray, dict[str, np.ndarray]]:
    weights = np.random.default_rng(3).dirichlet(np.full(40, 0.7))
    return weights, {name: offspring_counts(name, weights, 20000) for name in SCHEMES}


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_expected_offspring_counts(counts, name: str) -> None:
    weights, all_counts = counts
    c = all_counts[name]
    n = weights.size
    assert np.all(c.sum(axis=1) == n)
    se = np.maximum(c.std(axis=0, ddof=1), 1e-12) / np.sqrt(c.shape[0])
    deterministic = c.std(axis=0) == 0
    # a count that never varied in all draws: its mean error is below what 5 draws would show
    assert np.all(np.abs(c[0, deterministic] - n * weights[deterministic]) * c.shape[0] < 5)
    z = (c.mean(axis=0) - n * weights)[~deterministic] / se[~deterministic]
    assert np.abs(z).max() < stats.norm.ppf(1 - 0.01 / (2 * n)), np.abs(z).max()


def test_offspring_variances(counts) -> None:
    """Analytic per-particle variances where known, and the ordering of the totals."""
    weights, all_counts = counts
    n = weights.size
    var = {name: c.var(axis=0, ddof=1) for name, c in all_counts.items()}
    expected = n * weights
    frac = expected - np.floor(expected)
    remaining = frac.sum()
    analytic = {
        "multinomial": n * weights * (1 - weights),
        "residual": remaining * (frac / remaining) * (1 - frac / remaining),
        "systematic": frac * (1 - frac),
    }
    draws = all_counts["multinomial"].shape[0]
    for name, v in analytic.items():
        # sample variance of 20000 draws: relative standard error < sqrt(2 / draws) * (1 + kurtosis)
        np.testing.assert_allclose(var[name].sum(), v.sum(), rtol=6 * np.sqrt(2 / draws) * 3, err_msg=name)
    assert np.all(var["systematic"] <= var["stratified"] + 0.02)
    total = {name: v.sum() for name, v in var.items()}
    assert total["systematic"] < total["stratified"] < total["multinomial"]
    assert total["residual"] < total["multinomial"]
    assert np.all(np.abs(all_counts["systematic"] - expected) < 1.0)  # floor or ceil of n w_i


def test_normalisation_and_ess() -> None:
    log_w = np.array([-1000.0, -1000.0 + np.log(3.0), -np.inf])
    np.testing.assert_allclose(normalised(log_w), [0.25, 0.75, 0.0])
    assert effective_sample_size(log_w) == pytest.approx(1 / (0.25 ** 2 + 0.75 ** 2))
    assert effective_sample_size(np.zeros(10)) == pytest.approx(10)


@dataclass(frozen=True)
class HistoryModel:
    """Random walk whose state carries its own past (column t = value at frame t), so the
    MAP path from the genealogy can be checked against the history the particle carries."""

    n_frames: int = 40

    def initial(self, n: int, rng: np.random.Generator) -> ArrayState:
        x = np.full((n, self.n_frames), np.nan)
        x[:, 0] = rng.normal(size=n)
        return ArrayState(x)

    def propagate(self, state: ArrayState, frame: int, rng: np.random.Generator) -> ArrayState:
        x = state.x.copy()
        x[:, frame] = x[:, frame - 1] + rng.normal(size=state.n)
        return ArrayState(x)

    def observe(self, frame: int, state: ArrayState) -> tuple[np.ndarray, np.ndarray]:
        value = state.x[:, frame]
        return -0.5 * (value - np.sin(frame / 5)) ** 2 / 0.1, state.x.copy()


@pytest.mark.parametrize("lookahead", [None, LookAhead(tau=2, gamma=0.9)])
def test_map_path_is_the_ancestry_of_the_best_particle(lookahead) -> None:
    model = HistoryModel()
    config = SMCConfig(n_particles=300, ess_fraction=0.5, lookahead=lookahead, prune_every=3)
    result = run_smc(model, config, np.random.default_rng(5))
    assert result.resampled.sum() > 5
    path = result.map_path  # (T, T): row t = the ancestor's carried history at frame t
    assert path.shape == (model.n_frames, model.n_frames)
    # the value recorded at each frame along the traced path is the final particle's history
    np.testing.assert_array_equal(np.diag(path), path[-1])
    assert np.abs(path[-1] - np.sin(np.arange(model.n_frames) / 5)).mean() < 0.5


def test_genealogy_prune_keeps_living_paths() -> None:
    g = Genealogy()
    g.append(np.arange(4.0)[:, None], None)
    g.append(np.arange(10.0, 14.0)[:, None], np.array([0, 0, 3, 3]))
    g.append(np.arange(20.0, 24.0)[:, None], np.array([1, 1, 2, 3]))
    before = g.trace(2)[:, 0]
    np.testing.assert_array_equal(before, [3.0, 12.0, 22.0])
    new_rows = g.prune(np.array([2, 0]))
    assert g.stored_rows() == 2 + 2 + 2
    np.testing.assert_array_equal(g.trace(int(new_rows[2]))[:, 0], before)
    np.testing.assert_array_equal(g.trace(int(new_rows[0]))[:, 0], [0.0, 11.0, 20.0])
