"""Heading and turning (issue 13 item 3): the heading DOF lets walker particles follow a
turning walk.

A particle's walker plane turns to its torso yaw (DOF torso_up) at each heel strike, so
a turn is a sequence of straight steps, each in a new direction. Observed only through
the distance of their pelvis from a circular path (radius 4 m, the evaluation's turning
walk; Gaussian, sd 5 cm) and resampled every frame, particles of the AW prior with the
tracker's heading row go round the arc with headings along its tangent; with the
heading DOF frozen (sigma 0) they cannot.
"""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.priors.anthropomorphic import AnthropomorphicPrior
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.priors.dofs3d import DofParams
from problems.track.priors.falls import TRACKING_HEADING_ROW

RADIUS_M = 4.0
SD_M = 0.05


def _follow(prior: AnthropomorphicPrior, seconds: float = 4.0, n: int = 300, seed: int = 0):
    """After ``seconds`` s: the median angle the particles turned round the centre (rad),
    the circular mean of heading - tangent (rad; a path observation pins the heading only
    through the steps it makes, so single headings spread ~0.3 rad), and the largest
    per-frame weighted mean distance from the path (m)."""
    rng = np.random.default_rng(seed)
    state = prior.initial(n, rng, heading=0.0, heading_sd=0.02)
    pelvis0 = prior.joints(state)[:, JOINT_NAMES.index("pelvis")].mean(axis=0)
    centre = pelvis0[:2] + np.array([0.0, RADIUS_M])  # left turn from heading 0
    worst = 0.0
    for _ in range(int(seconds * prior.fps)):
        state = prior.step(state, rng)
        rel = prior.joints(state)[:, JOINT_NAMES.index("pelvis"), :2] - centre
        error = np.abs(np.linalg.norm(rel, axis=1) - RADIUS_M)
        log_w = -0.5 * (error / SD_M) ** 2 - np.where(state.fallen, np.inf, 0.0)
        w = np.exp(log_w - log_w.max())
        worst = max(worst, float(np.sum(w * error) / w.sum()))
        state = state.take(rng.choice(n, n, p=w / w.sum()))
    rel = prior.joints(state)[:, JOINT_NAMES.index("pelvis"), :2] - centre
    turned = np.unwrap(np.arctan2(rel[:, 0], -rel[:, 1]))  # 0 at the start, + to the left
    heading_bias = np.angle(np.mean(np.exp(1j * (state.heading - turned))))  # tangent angle = turned angle
    return float(np.median(turned)), float(abs(heading_bias)), worst


@pytest.mark.slow
def test_heading_dof_follows_a_4_m_turn_and_frozen_heading_does_not():
    turning = AnthropomorphicPrior(fps=30.0, dof_rows={"torso_up": DofParams(*TRACKING_HEADING_ROW)})
    turned, heading_bias, worst = _follow(turning)
    # ~1.4 m/s for 4 s on a 4 m radius: measured 1.45 rad round the arc, heading bias
    # 0.04 rad, path error <= 3.9 cm; frozen heading: 2.4 m off the path
    assert turned > 1.0
    assert heading_bias < 0.15
    assert worst < 0.1
    frozen = AnthropomorphicPrior(fps=30.0, dof_rows={"torso_up": DofParams(0.75, 0.0, 0.0, 0.0)})
    _, _, worst_frozen = _follow(frozen)
    assert worst_frozen > 3 * worst
