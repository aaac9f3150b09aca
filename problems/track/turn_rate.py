"""A persistent turn rate for the walker priors (not in the thesis): each particle's plane
heading turns between heel strikes at a rate that is itself a mean-reverting random walk.

Why: the walker priors turn only at heel strikes, to the torso's heading (DOF torso_up),
and the video tracker springs that heading to the plane (``WalkerPrior.torso_coupling``,
1000 1/s^2), so a set's heading spreads by ~2 deg per step and never keeps turning: on the
turning render (0 -> 77 deg over 5 s, ~15 deg/s) the AW video track's hip heading stays
within -12.4..+8.4 deg and the walker matches the image by walking away along the viewing
ray (``results/track/video-refine/turning_loss.txt``). A turn at each strike drawn
independently (session 10, ``results/track/video-heading``) does not persist from step to
step; a turn *rate* carried by each particle does, and resampling keeps the rates that
follow the person's curve.

Model (per particle, world time step dt s): the rate omega (rad/s, ccw about z) follows an
Ornstein-Uhlenbeck process with stationary sd ``sd`` (rad/s) and time constant ``tau`` s,
omega' = a omega + sqrt(1 - a^2) sd e, a = exp(-dt / tau), e ~ N(0, 1), starting at 0; on a
frame without a heel strike each upright walker's plane heading turns by omega' dt about its
stance contact (the contact point stays where it is, the origin moves with the turn). On a
heel-strike frame the plane takes the torso heading as before (no extra turn), so the
tracker's Metropolis moves (``moves.WalkerMoves``), which set the plane from the torso on
strike frames and keep the state's plane otherwise, stay consistent with this prior: the
torso's spring rest is the turned plane heading of the frame before. The rate is kept in
``WalkerState.extra["turn_rate"]`` (resampled with the particle).

``with_turn_rate(prior, sd, tau)`` installs it on one prior instance (its ``step``); the
tracker does not use it by default (a measured option: ``results/track/video-turn``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from problems.track.priors.body_pose import plane_axes
from problems.track.priors.state import WalkerState
from problems.track.priors.walker_prior import WalkerPrior

KEY = "turn_rate"
"""``WalkerState.extra`` key of each particle's turn rate (rad/s)."""


def turned(prior: WalkerPrior, before: WalkerState, after: WalkerState, sd: float, tau: float,
           rng: np.random.Generator) -> WalkerState:
    """``after`` (``prior.step(before)``) with each particle's turn rate stepped and, on frames
    without a heel strike, its upright walker's plane heading turned by rate x dt about the
    stance contact (see the module doc). sd rad/s, tau s."""
    dt = float(prior.dt)
    n = after.n
    rate = np.asarray(before.extra.get(KEY, np.zeros(n)), float)
    a = float(np.exp(-dt / tau))
    rate = a * rate + np.sqrt(1.0 - a * a) * sd * rng.standard_normal(n)
    struck = ~np.isclose(after.stride_time, before.stride_time + dt)
    turn = np.where(struck | after.fallen, 0.0, rate * dt)
    heading = after.heading + turn
    contact = prior.stepper.contact_x(after.x)[:, None]
    origin = after.origin + contact * (plane_axes(after.heading, prior.slope)[:, :, 0]
                                       - plane_axes(heading, prior.slope)[:, :, 0])
    return dataclasses.replace(after, heading=heading, origin=origin, extra=dict(after.extra, **{KEY: rate}))


def with_turn_rate(prior: WalkerPrior, sd: float, tau: float) -> WalkerPrior:
    """``prior`` (a ``WalkerPrior``) with the turn rate installed on this instance: its ``step``
    returns :func:`turned` of the walker's own step. sd (rad/s) > 0, tau (s) > 0."""
    if not (sd > 0 and tau > 0):
        raise ValueError(f"turn rate sd and tau must be > 0, got {sd}, {tau}")
    if not hasattr(prior, "stepper"):
        raise ValueError("the turn rate needs a walker prior (the kinematic prior has no plane heading)")
    own_step = prior.step

    def step(state: WalkerState, rng: np.random.Generator) -> WalkerState:
        return turned(prior, state, own_step(state, rng), sd, tau, rng)

    prior.step = step
    prior.turn_rate = (float(sd), float(tau))
    return prior
