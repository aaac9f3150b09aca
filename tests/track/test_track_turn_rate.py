"""The walkers' persistent turn rate (``problems/track/turn_rate.py``; issue 13 item 6's video
turning walk): a noise-free walker (fixed controls, no 3D DOF noise) with the video tracker's
torso coupling and a constant rate turns at that rate with its stance foot planted between
strikes, and walks the circle that turn makes; the rate itself has the Ornstein-Uhlenbeck
process's variance."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

from problems.track.priors.anthropomorphic import AnthropomorphicPrior
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.priors.dofs3d import TABLE_3_1
from problems.track.turn_rate import KEY, with_turn_rate

FPS = 30.0
QUIET = {name: dataclasses.replace(row, sigma=0.0) for name, row in TABLE_3_1.items()}


@pytest.fixture(scope="module")
def controls():
    prior = AnthropomorphicPrior(fps=FPS)
    row = int(prior.table.nearest(5.0, 0.7, 0.0)[0, 0])
    return prior.table.kappa_iota(row)


def _walker(controls, sd: float, tau: float) -> AnthropomorphicPrior:
    prior = AnthropomorphicPrior(fps=FPS, fixed_controls=controls, dof_rows=QUIET)
    prior.torso_coupling = 1000.0  # the video tracker's (tracking_calibration.TRACKING_TORSO_COUPLING)
    return with_turn_rate(prior, sd, tau)


def test_constant_rate_turns_about_the_planted_foot_and_walks_a_circle(controls):
    rate = 0.3  # rad/s, about the turning render's 77 deg in 5 s
    prior = _walker(controls, 1e-12, 1e12)  # the rate stays where it starts
    rng = np.random.default_rng(0)
    state = prior.initial(1, rng, heading=0.0, speed_kmh=5.0, step_length=0.7)
    state = dataclasses.replace(state, extra=dict(state.extra, **{KEY: np.array([rate])}))
    pelvis = [prior.joints(state)[0, JOINT_NAMES.index("pelvis"), :2]]
    seconds = 3.0
    for _ in range(int(seconds * FPS)):
        own = AnthropomorphicPrior.step(prior, state, copy.deepcopy(rng))  # the walker's step, not turned
        nxt = prior.step(state, rng)
        struck = not np.isclose(nxt.stride_time[0], state.stride_time[0] + prior.dt)
        if struck:
            assert nxt.heading[0] == own.heading[0]  # the plane takes the torso's heading
        else:  # turned about the stance contact: the planted foot's contact does not move
            np.testing.assert_allclose(prior.contact(nxt), prior.contact(own), atol=1e-12)
            assert nxt.heading[0] - own.heading[0] == pytest.approx(rate * prior.dt, abs=1e-12)
        state = nxt
        pelvis.append(prior.joints(state)[0, JOINT_NAMES.index("pelvis"), :2])
    assert not state.fallen[0]
    # strike frames take the torso's heading (it springs to the plane of the frame before):
    # measured 0.890 of 0.9 rad
    assert 0.95 * rate * seconds < state.heading[0] < rate * seconds
    p = np.array(pelvis)
    # the pelvis path's circle (least squares through its points) against the circle whose
    # chord from the first to the last point turns the walk by the heading's turn:
    # R = chord / (2 sin(turn / 2)); measured 4.71 m and 4.69 m
    A = np.column_stack([2 * p, np.ones(len(p))])
    cx, cy, c = np.linalg.lstsq(A, (p ** 2).sum(axis=1), rcond=None)[0]
    radius = np.sqrt(c + cx ** 2 + cy ** 2)
    chord = np.linalg.norm(p[-1] - p[0])
    assert radius == pytest.approx(chord / (2 * np.sin(state.heading[0] / 2)), rel=0.03)
    assert cy > 0  # a positive (ccw) rate turns left


def test_rate_is_an_ou_process_with_the_stationary_sd(controls):
    sd, tau, n = 0.3, 0.5, 400
    prior = _walker(controls, sd, tau)
    rng = np.random.default_rng(1)
    state = prior.initial(n, rng, heading=0.0, speed_kmh=5.0, step_length=0.7)
    frames = int(1.0 * FPS)
    for _ in range(frames):
        state = prior.step(state, rng)
    expected = sd * np.sqrt(1 - np.exp(-2 * frames * prior.dt / tau))
    # sample sd of 400 draws: relative standard error 1 / sqrt(2 n) = 3.5 %; 4 of them
    assert np.std(state.extra[KEY]) == pytest.approx(expected, rel=0.14)
    assert abs(np.mean(state.extra[KEY])) < 4 * expected / np.sqrt(n)


@pytest.mark.parametrize("sd, tau", [(0.0, 1.0), (0.3, 0.0), (-1.0, 1.0)])
def test_bad_settings_are_refused(controls, sd, tau):
    with pytest.raises(ValueError, match="sd and tau"):
        _walker(controls, sd, tau)
