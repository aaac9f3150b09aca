"""The walker's heading turned by where its new step is placed (a measured option of the walker
priors, ``WalkerPrior.step_turn``; 0 = off, the default).

Why: a walker's plane heading changes only at heel strikes, to the torso's yaw (DOF torso_up),
whose row springs to the plane (``tracking_calibration.TRACKING_TORSO_COUPLING``), so a step turns
by ~3 deg sd; the new stance foot's placement ``d`` ~ N(0, origin_sd^2 I) (m, world horizontal) moves
the foot sideways without turning the walker: it crabs. A person turns by placing the step off the
line of travel. Here the new plane heading is

    heading = torso_up + gain * atan2(d . left, shift + d . forward)

(rad; ``left``, ``forward`` the old plane's horizontal axes, ``shift`` m the walker's own step along
the old plane): the angle by which the placement turns the step from the old stance contact, times
``gain``. The heading is a deterministic function of the sampled (torso_up, d), so neither the
prior's density nor the Metropolis moves' (``moves.WalkerMoves``, which apply the same function)
change: only where the walker then walks.

Measured at gain 1 with the sole term (``sole_sd_px=2``), AW video cases, 100 particles, abs / rel mm, sole
alone -> with it (results/track/kp-turn job 1): turning walk seed 0 2025.1 / 263.1 -> 2364.5 / 276.3 (the MAP
turns the wrong way, hip yaw to -46.8 deg against the truth's +95.4), seed 1 lost at 145 -> lost at 165
(1597.9 / 251.9 -> 1623.8 / 229.0), walk seed 0 95.6 / 59.9 -> 205.7 / 65.2: not used.
"""

from __future__ import annotations

import numpy as np


def strike_heading(torso_up: np.ndarray, drift: np.ndarray, shift: np.ndarray, axes_old: np.ndarray,
                   gain: float) -> np.ndarray:
    """(N,) new plane heading (rad) of struck walkers: ``torso_up`` (N,) rad, placement ``drift``
    (N, 2) m, walker step ``shift`` (N,) m along the old plane, ``axes_old`` (N, 3, 3) the old
    plane's axes (``body_pose.plane_axes``: columns forward, left, normal); ``gain`` 0 returns
    ``torso_up`` itself."""
    if gain == 0:
        return torso_up
    forward, left = axes_old[:, :2, 0], axes_old[:, :2, 1]
    along = shift + np.einsum("nk,nk->n", drift, forward)
    return torso_up + gain * np.arctan2(np.einsum("nk,nk->n", drift, left), np.maximum(along, 1e-3))
