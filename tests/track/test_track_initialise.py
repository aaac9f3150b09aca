"""problems.track.initialise.best_phase: the start search scores each (stance leg, phase)
candidate at its best ground offset (a stand-in walker and likelihood where the candidate
at the walking line's point has the swapped legs and the right one sits 0.2/-0.1 m away)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.initialise import START_REACH_M, START_STEPS, Guess, best_phase


class _PointPrior:
    """One joint at the start position (x, y) m whose height codes ``initial``'s
    (phase, stance leg) as phase + 10 [left]; the search moves x, y."""

    joint_names = ("pelvis",)

    def initial(self, n, rng, position, heading, speed_kmh, phase, stance_left, **spreads):
        return np.array([[[position[0], position[1], phase + 10.0 * stance_left]]]).repeat(n, 0)

    def joints(self, state):
        return state


class _PeakedLikelihood:
    """Frame 0: right leg stance, phase 3/8 peaks at 0 at (0.2, -0.1) m from the guess; the
    swapped legs peak at -1 at the guess itself; everything else -50."""

    def __init__(self, guess):
        self.right = np.array(guess) + [0.2, -0.1]
        self.swapped = np.array(guess)

    def log_likelihood(self, frame, joints, names):
        xy, left = joints[:, 0, :2], joints[:, 0, 2] > 5
        at_phase = np.isclose(joints[:, 0, 2] - 10.0 * left, 0.375)
        score = np.where(at_phase & ~left, -100 * np.sum((xy - self.right) ** 2, axis=1), -50.0)
        return np.where(at_phase & left, -1 - 100 * np.sum((xy - self.swapped) ** 2, axis=1), score)


GUESS = Guess(position=(1.0, 2.0), heading=0.3, speed_kmh=5.0)


def test_default_search_finds_the_right_legs_at_their_offset() -> None:
    found = best_phase(_PointPrior(), _PeakedLikelihood(GUESS.position), GUESS, np.random.default_rng(0))
    assert (found.phase, found.stance_left) == (0.375, False)
    assert found.position == pytest.approx((1.2, 1.9), abs=1e-12)  # on the 0.1 m grid
    assert (found.heading, found.speed_kmh) == (0.3, 5.0)
    assert (START_REACH_M, START_STEPS) == (0.4, 9)


@pytest.mark.parametrize("options", [{"reach_m": 0.0}, {"steps": 1}])
def test_without_offsets_the_point_candidates_pick_the_swapped_legs(options) -> None:
    plain = best_phase(_PointPrior(), _PeakedLikelihood(GUESS.position), GUESS, np.random.default_rng(0), **options)
    assert (plain.phase, plain.stance_left, plain.position) == (0.375, True, (1.0, 2.0))


@pytest.mark.parametrize("options", [{"reach_m": -0.1}, {"steps": 0}, {"reach_m": float("nan")}])
def test_bad_search_options_raise(options) -> None:
    with pytest.raises(ValueError):
        best_phase(_PointPrior(), _PeakedLikelihood(GUESS.position), GUESS, np.random.default_rng(0), **options)


def test_start_reach_by_observation_kind() -> None:
    from problems.track.initialise import KEYPOINT_START_REACH_M, start_reach

    assert start_reach("video") == START_REACH_M == 0.4
    assert start_reach("keypoints") == KEYPOINT_START_REACH_M == 0.0
