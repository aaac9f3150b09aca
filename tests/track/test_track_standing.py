"""The walkers' standing mode (``problems/track/standing.py``; issue 13 item 8, vtest's man who
stops at a sign): a pause is a pure time shift of the walker's own motion (a noise-free walker
paused for 4 frames is, 4 frames later, where the unpaused one was), it holds the stance foot
and the pelvis in place, and the flag switches at its rates."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from problems.track.priors.anthropomorphic import AnthropomorphicPrior
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.priors.dofs3d import TABLE_3_1
from problems.track.standing import KEY, paused, with_standing

FPS = 30.0
QUIET = {name: dataclasses.replace(row, sigma=0.0) for name, row in TABLE_3_1.items()}


@pytest.fixture(scope="module")
def walker():
    prior = AnthropomorphicPrior(fps=FPS)
    row = int(prior.table.nearest(5.0, 0.7, 0.0)[0, 0])
    controls = prior.table.kappa_iota(row)
    return AnthropomorphicPrior(fps=FPS, fixed_controls=controls, dof_rows=QUIET)


def test_a_pause_is_a_time_shift_of_the_walker(walker):
    rng = np.random.default_rng(0)
    start = walker.initial(1, rng, heading=0.3, speed_kmh=5.0, step_length=0.7)
    plain, shifted = start, start
    pause = 4
    for k in range(24):  # through a heel strike (period 0.504 s)
        plain = walker.step(plain, rng) if k < 24 - pause else plain
        stand = np.array([6 <= k < 6 + pause])
        held = shifted
        shifted = paused(walker, shifted, walker.step(shifted, rng), stand)
        if stand[0]:
            np.testing.assert_array_equal(shifted.x, held.x)
            np.testing.assert_array_equal(walker.contact(shifted), walker.contact(held))
            pelvis = JOINT_NAMES.index("pelvis")
            np.testing.assert_allclose(walker.joints(shifted)[:, pelvis], walker.joints(held)[:, pelvis], atol=1e-12)
            assert shifted.stride_time[0] == pytest.approx(held.stride_time[0] + walker.dt)
    assert plain.stride_time[0] < 0.3  # a heel strike happened in both
    np.testing.assert_allclose(shifted.x, plain.x, atol=1e-12)
    np.testing.assert_allclose(shifted.origin, plain.origin, atol=1e-12)
    np.testing.assert_allclose(shifted.heading, plain.heading, atol=1e-12)
    np.testing.assert_allclose(shifted.stride_time, plain.stride_time, atol=1e-12)  # both from the strike


def test_flag_switches_at_its_rates(walker):
    rate_stop, rate_go, n = 20.0, 10.0, 2000  # p_stop 0.487, p_go 0.283 per 30-Hz frame
    prior = with_standing(AnthropomorphicPrior(fps=FPS, fixed_controls=walker.fixed_controls, dof_rows=QUIET),
                          rate_stop, rate_go)
    rng = np.random.default_rng(1)
    state = prior.initial(n, rng, heading=0.0, speed_kmh=5.0, step_length=0.7)
    state = prior.step(state, rng)
    p_stop = 1 - np.exp(-rate_stop / FPS)
    assert state.extra[KEY].mean() == pytest.approx(p_stop, abs=4 * np.sqrt(p_stop * (1 - p_stop) / n))
    was = state.extra[KEY] > 0.5
    state = prior.step(state, rng)
    p_go = 1 - np.exp(-rate_go / FPS)
    went = np.mean(state.extra[KEY][was] < 0.5)
    assert was.sum() > 800
    assert went == pytest.approx(p_go, abs=4 * np.sqrt(p_go * (1 - p_go) / was.sum()))  # 4 binomial sd: 0.058


def test_bad_rates_are_refused(walker):
    with pytest.raises(ValueError, match="rates"):
        with_standing(walker, 0.0, 1.0)
