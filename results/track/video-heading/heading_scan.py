"""A heading turn at each heel strike and a lattice scan move over it (video tracker experiment).

Why: the video tracker's walker sets its plane heading at each heel strike to the torso
heading (DOF torso_up), whose (3.17) row springs to the plane heading
(``tracking_calibration.TRACKING_TORSO_COUPLING``), so a step turns by ~3 deg (sd) at most:
the turning walk (radius 4 m, ~9.5 deg per step) cannot be followed, and a straight walk's
heading error, once made, is undone only by a few-sigma draw per step
(``results/track/video-6991a92/provenance.md``: the walk's steps point +10..+16 deg off).

The model change (``strike_turn_sd`` rad): on a heel-strike frame the torso heading's
transition gets an extra independent N(0, strike_turn_sd^2) turn, so the new plane heading is
the old one plus a turn of sd sqrt(s^2 + strike_turn_sd^2), s = dt^2 sigma the row's own
per-frame sd. ``widen_strike_rows`` applies it to (3.17) parameter arrays.

The move (``scan_move``): for each upright particle on its heel-strike frame, a
multiple-try Metropolis move of the plane heading h over the lattice h + k delta,
k = -K..K (``half_width`` = K delta): the proposal picks j with probability proportional to
the tempered target pi(h + j delta) = N(h + j delta; base, sd^2) g(h + j delta)^beta
(g: the frame's likelihood of the body turned about the new stance contact) and is accepted
with probability min(1, Z(h) / Z(h')), Z(x) the target summed over x's own lattice; this
kernel leaves pi invariant (the proposal ratio q(h | h') / q(h' | h) = Z(h) / Z(h') pi(h) /
pi(h')), so the annealed update's set stays properly weighted (no weight change). Units:
rad, m; natural log units.

Measured, not used by the tracker (``results/track/video-heading/``: patched into the video
cases' first 60 frames by its ``turn_ab.py``, AW, 100 particles, seed 0, abs / rel mm; base ->
turn 5 deg -> 10 deg: walk 169 / 68 -> 108 / 64 -> 199 / 77, turning 214 / 73 -> 272 / 67 -> 277 /
65, OpenSim 293 / 151 -> 285 / 165 at 5 deg): no setting lowers the absolute error on all three.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np
from scipy.special import logsumexp

from problems.track.priors.body_pose import plane_axes
from problems.track.priors.state import DOF, WalkerState

SCAN_HALF_WIDTH_RAD = np.deg2rad(20.0)
SCAN_STEP_RAD = np.deg2rad(2.5)


def strike_rows(before: WalkerState, state: WalkerState) -> np.ndarray:
    """(N,) bool: the upright particles whose legs swapped between ``before`` and ``state``
    (a heel strike on this frame)."""
    return (state.stance_left != before.stance_left) & ~state.fallen


def widen_strike_rows(arrays: dict[str, np.ndarray], rows: np.ndarray, turn_sd: float, dt: float
                      ) -> dict[str, np.ndarray]:
    """(3.17) parameter arrays (N, 13) with the torso_up row's sigma (rad/s^2) on ``rows`` (N,)
    raised so that its per-frame sd dt^2 sigma becomes sqrt((dt^2 sigma)^2 + turn_sd^2)."""
    if turn_sd <= 0 or not np.any(rows):
        return arrays
    out = dict(arrays)
    sigma = np.array(arrays["sigma"], dtype=float, copy=True)
    up = DOF["torso_up"]
    sigma[rows, up] = np.sqrt(sigma[rows, up] ** 2 + (turn_sd / dt ** 2) ** 2)
    out["sigma"] = sigma
    return out


def turned(prior, state: WalkerState, rows: np.ndarray, heading: np.ndarray) -> WalkerState:
    """The particles ``rows`` of ``state`` (on their heel-strike frame) with plane and torso
    heading ``heading`` (len(rows),) rad, the body turned about the new stance contact as
    ``WalkerPrior.step`` turns it (contact at the walker's angles before the frame's angle
    diffusion)."""
    sub = state.take(rows)
    nq = prior.stepper.n_q
    x_pre = sub.x.copy()
    x_pre[:, :nq] -= sub.angle_drift
    contact = prior.stepper.contact_x(x_pre)[:, None]
    origin = sub.origin + contact * (plane_axes(sub.heading, prior.slope)[:, :, 0]
                                     - plane_axes(heading, prior.slope)[:, :, 0])
    psi = sub.psi.copy()
    psi[:, DOF["torso_up"]] = heading
    return dataclasses.replace(sub, origin=origin, heading=np.asarray(heading, float), psi=psi)


def scan_move(prior, state: WalkerState, rows: np.ndarray, base: np.ndarray, sd: np.ndarray,
              log_g: np.ndarray, beta: float, likelihood: Callable[[np.ndarray, np.ndarray], np.ndarray],
              rng: np.random.Generator, half_width: float = SCAN_HALF_WIDTH_RAD, step: float = SCAN_STEP_RAD,
              chunk: int = 1500) -> tuple[WalkerState, np.ndarray, float]:
    """One lattice multiple-try Metropolis move (module doc) of the heading of the particles
    ``rows`` (int indices) of ``state``; ``base``, ``sd`` (len(rows),) rad: the torso_up
    transition's mean and sd of those particles; ``log_g`` (N,) the frame's log-likelihoods of
    ``state``; ``likelihood(joints (M, J, 3), particle indices (M,)) -> (M,)``. Returns the moved
    state, its log_g and the acceptance rate."""
    if not len(rows):
        return state, log_g, 0.0
    k = int(round(half_width / step))
    offsets = np.arange(-2 * k, 2 * k + 1) * step  # the current lattice (|j| <= k) and each proposal's
    h0 = state.heading[rows]
    grid = h0[:, None] + offsets[None, :]  # (R, 4k + 1)
    flat_rows = np.repeat(rows, len(offsets))
    flat_h = grid.ravel()
    g = np.empty(flat_h.size)
    for a in range(0, flat_h.size, chunk):
        sel = slice(a, a + chunk)
        g[sel] = likelihood(prior.joints(turned(prior, state, flat_rows[sel], flat_h[sel])), flat_rows[sel])
    g = g.reshape(grid.shape)
    g[:, 2 * k] = log_g[rows]  # the current state's own value
    with np.errstate(invalid="ignore"):
        log_pi = -0.5 * ((grid - base[:, None]) / sd[:, None]) ** 2 + beta * np.where(np.isfinite(g), g, -np.inf)
    log_pi = np.where(np.isfinite(g), log_pi, -np.inf)
    inner = slice(k, 3 * k + 1)
    log_z0 = logsumexp(log_pi[:, inner], axis=1)
    p = np.exp(log_pi[:, inner] - log_z0[:, None])
    u = rng.random(len(rows))
    j = np.minimum((np.cumsum(p, axis=1) < u[:, None]).sum(axis=1), 2 * k)  # index in the inner lattice
    centre = k + j  # the proposal's index in the full lattice
    window = centre[:, None] + np.arange(-k, k + 1)[None, :]
    log_z1 = logsumexp(np.take_along_axis(log_pi, window, axis=1), axis=1)
    accept = np.log(rng.random(len(rows))) < log_z0 - log_z1
    accept &= j != k
    new_h = grid[np.arange(len(rows)), centre]
    moved = rows[accept]
    if moved.size:
        new = turned(prior, state, moved, new_h[accept])
        state = _put(state, moved, new)
        log_g = log_g.copy()
        log_g[moved] = g[np.arange(len(rows)), centre][accept]
    return state, log_g, float(np.mean(accept))


def _put(state: WalkerState, rows: np.ndarray, sub: WalkerState) -> WalkerState:
    """``state`` with the particles ``rows`` replaced by ``sub``'s origin, heading and psi."""
    origin, heading, psi = state.origin.copy(), state.heading.copy(), state.psi.copy()
    origin[rows], heading[rows], psi[rows] = sub.origin, sub.heading, sub.psi
    return dataclasses.replace(state, origin=origin, heading=heading, psi=psi)
