"""Resampling schemes for the SMC engine: multinomial, stratified, systematic, residual.

Each scheme maps normalised weights w (N,) to n ancestor indices such that the expected
number of copies of particle i is n * w_i (all four are unbiased); they differ in the
variance of those offspring counts (Douc, Cappe & Moulines 2005):

* multinomial: counts ~ Multinomial(n, w); Var(count_i) = n w_i (1 - w_i);
* residual: floor(n w_i) copies kept deterministically, the R remaining draws
  multinomial on the fractional parts; Var = R r_i (1 - r_i), r_i = frac(n w_i) / R;
* stratified: one uniform draw in each of the n strata [k/n, (k+1)/n);
* systematic: a single uniform shared by all strata; each count is floor(n w_i) or
  ceil(n w_i), the smallest possible variance frac(n w_i) (1 - frac(n w_i)).

The schemes are typed objects so the choice is made once, at the edge (``resampler``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Protocol

import numpy as np


class Resampler(Protocol):
    """Draws ancestor indices from normalised weights."""

    name: str

    def __call__(self, weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n,) int ancestor indices, sorted ascending, drawn according to ``weights`` (N,)."""
        ...


def _inverse_cdf(weights: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Indices i with cumsum(w)[i-1] <= u < cumsum(w)[i], for sorted u in [0, 1)."""
    cdf = np.cumsum(weights)
    cdf[-1] = np.inf  # guards against round-off in the last bin (sum(w) = 1 - eps)
    return np.searchsorted(cdf, u, side="right")


@dataclass(frozen=True)
class Multinomial:
    """n independent draws from the categorical distribution w."""

    name: str = "multinomial"

    def __call__(self, weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        return _inverse_cdf(weights, np.sort(rng.random(n)))


@dataclass(frozen=True)
class Stratified:
    """One uniform draw in each stratum [k/n, (k+1)/n)."""

    name: str = "stratified"

    def __call__(self, weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        return _inverse_cdf(weights, (np.arange(n) + rng.random(n)) / n)


@dataclass(frozen=True)
class Systematic:
    """The strata of ``Stratified`` sharing a single uniform offset."""

    name: str = "systematic"

    def __call__(self, weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        return _inverse_cdf(weights, (np.arange(n) + rng.random()) / n)


@dataclass(frozen=True)
class Residual:
    """floor(n w_i) deterministic copies, the rest multinomial on the remainders."""

    name: str = "residual"

    def __call__(self, weights: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
        expected = n * weights
        counts = np.floor(expected).astype(np.int64)
        remaining = n - int(counts.sum())
        if remaining > 0:
            fractional = expected - counts
            counts += rng.multinomial(remaining, fractional / fractional.sum())
        return np.repeat(np.arange(weights.size), counts)


SCHEMES: Mapping[str, type] = MappingProxyType({cls.name: cls for cls in (Multinomial, Stratified, Systematic, Residual)})


def resampler(name: str) -> Resampler:
    """The resampling scheme called ``name`` (one of ``SCHEMES``)."""
    try:
        return SCHEMES[name]()
    except KeyError:
        raise ValueError(f"unknown resampling scheme {name!r}; choose from {sorted(SCHEMES)}") from None
