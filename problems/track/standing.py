"""A standing mode for the walker priors (not in the thesis): a walker may pause.

Why: a walker prior cannot stand, and on vtest.avi the man stops at a sign for seconds; the
gated AW track keeps him to frame 66, then steps out of his window and every walker has
fallen at 74 (``results/track/vtest-17f1dac``). Here each particle carries a flag
(``WalkerState.extra["standing"]``, 1.0 standing, 0.0 walking): per frame of dt s a walking
particle stops with probability 1 - exp(-dt rate_stop) and a standing one walks on with
probability 1 - exp(-dt rate_go) (rates 1/s; the flag is drawn before the frame). While it
stands the walker pauses where it is: its state (angles and velocities, limits, stance leg,
stance origin, plane heading, strike angle, placement) is held from the frame before and no
heel strike happens, its stride clock runs on, and only its 3D DOFs step (as the walker's own
frame draws them; torso, arms, knees move about the paused legs). Walking on, it resumes with
the velocities it paused with. The tracker's Metropolis moves (``moves.WalkerMoves``) see a
paused frame as a frame without a heel strike (the stride clock advances by dt).

``with_standing(prior, rate_stop, rate_go)`` installs it on one prior instance (its ``step``);
the tracker does not use it by default (a measured option: ``results/track/vtest-stand``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from problems.track.priors.state import WalkerState
from problems.track.priors.walker_prior import WalkerPrior

KEY = "standing"
"""``WalkerState.extra`` key of each particle's standing flag (1.0 standing, 0.0 walking)."""

HELD = ("x", "active", "stance_left", "origin", "heading", "strike_angle", "placement")
"""The walker's state a standing particle keeps from the frame before."""


def paused(prior: WalkerPrior, before: WalkerState, after: WalkerState, standing: np.ndarray) -> WalkerState:
    """``after`` (``prior.step(before)``) with the particles flagged in ``standing`` (N,) bool
    paused: ``HELD`` taken from ``before``, the stride clock ``before``'s + dt, no origin or
    angle drift drawn; their 3D DOFs (psi) are ``after``'s. The flag is stored in ``extra``."""
    s = np.asarray(standing, bool) & ~before.fallen
    changes = {}
    for name in HELD:
        new, old = getattr(after, name), getattr(before, name)
        mask = s.reshape((-1,) + (1,) * (np.ndim(new) - 1))
        changes[name] = np.where(mask, old, new)
    changes["stride_time"] = np.where(s, before.stride_time + prior.dt, after.stride_time)
    changes["drift"] = np.where(s[:, None], 0.0, after.drift)
    changes["angle_drift"] = np.where(s[:, None], 0.0, after.angle_drift)
    changes["fallen"] = np.where(s, before.fallen, after.fallen)
    extra = dict(after.extra, **{KEY: s.astype(float)})
    return dataclasses.replace(after, extra=extra, **changes)


def with_standing(prior: WalkerPrior, rate_stop: float, rate_go: float) -> WalkerPrior:
    """``prior`` (a ``WalkerPrior``) with the standing mode installed on this instance: its
    ``step`` draws each particle's flag, then returns :func:`paused` of the walker's own step.
    rate_stop, rate_go (1/s) > 0."""
    if not (rate_stop > 0 and rate_go > 0):
        raise ValueError(f"standing rates must be > 0, got {rate_stop}, {rate_go}")
    if not hasattr(prior, "stepper"):
        raise ValueError("the standing mode needs a walker prior (the kinematic prior can stand already)")
    own_step = prior.step
    p_stop, p_go = (1.0 - np.exp(-prior.dt * r) for r in (rate_stop, rate_go))

    def step(state: WalkerState, rng: np.random.Generator) -> WalkerState:
        was = np.asarray(state.extra.get(KEY, np.zeros(state.n)), float) > 0.5
        u = rng.random(state.n)
        standing = np.where(was, u >= p_go, u < p_stop)
        return paused(prior, state, own_step(state, rng), standing)

    prior.step = step
    prior.standing_rates = (float(rate_stop), float(rate_go))
    return prior
