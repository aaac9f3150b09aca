"""problems.track.heading_check: the hip-axis heading, angle wrapping and bad input (the
tracking run itself takes ~30 s and is not repeated here)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.heading_check import hip_heading, main, wrapped_deg

NAMES = ("pelvis", "l_hip", "r_hip")


@pytest.mark.parametrize("heading", [0.0, 0.5, -2.0, 3.0])
def test_hip_heading_is_the_facing_direction(heading: float) -> None:
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left = np.cross([0.0, 0.0, 1.0], forward)
    X = np.stack([np.zeros(3), 0.09 * left + [0, 0, 1.0], -0.09 * left + [0, 0, 1.0]]) + [2.0, -1.0, 0.0]
    assert hip_heading(X, NAMES) == pytest.approx(heading, abs=1e-12)
    assert hip_heading(np.stack([X, X]), NAMES) == pytest.approx([heading] * 2, abs=1e-12)


def test_wrapped_deg() -> None:
    assert wrapped_deg(np.radians([0.0, 190.0, -190.0, 360.0 + 30.0])) == pytest.approx([0.0, -170.0, 170.0, 30.0])


@pytest.mark.parametrize("argv", [["--particles", "5"], ["--frames", "1"], ["--clip", "opensim_walk"], ["--every", "0"],
                                  ["--torso-coupling", "-1"], ["--prior", "kinematic", "--torso-coupling", "100"],
                                  ["--moves", "0"], ["--phases", "0"], ["--anneal-ess", "1"], ["--start-reach", "-1"], ["--image", "nonsense"],
                                  ["--image", "flow_weight=x"], ["--image", "colour=1"]])
def test_bad_input_is_one_line_exit_2(argv, tmp_path, capsys) -> None:
    out = tmp_path / "r.json"
    with pytest.raises(SystemExit) as e:
        main(argv + ["--json", str(out)])
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()


def test_unwritable_json_is_exit_2(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--json", str(tmp_path)])
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


class _PointPrior:
    """A stand-in walker for the start search: one joint at the start position (x, y) m whose
    height codes ``initial``'s (phase, stance leg) as phase + 10 [left] (the search moves x, y)."""

    joint_names = ("pelvis",)

    def initial(self, n, rng, position, heading, speed_kmh, phase, stance_left, **spreads):
        return np.array([[[position[0], position[1], phase + 10.0 * stance_left]]]).repeat(n, 0)

    def joints(self, state):
        return state


class _PeakedLikelihood:
    """Frame 0 only: the right candidate (right leg stance, phase 3/8) peaks at 0 at a ground
    offset (0.2, -0.1) m from the guess; the swapped legs peak at -1 at the guess itself."""

    def __init__(self, guess):
        self.right = np.array(guess) + [0.2, -0.1]
        self.swapped = np.array(guess)

    def log_likelihood(self, frame, joints, names):
        xy, left = joints[:, 0, :2], joints[:, 0, 2] > 5
        phase = joints[:, 0, 2] - 10.0 * left
        score = np.full(len(joints), -50.0)
        at_phase = np.isclose(phase, 0.375)
        score = np.where(at_phase & ~left, -100 * np.sum((xy - self.right) ** 2, axis=1), score)
        return np.where(at_phase & left, -1 - 100 * np.sum((xy - self.swapped) ** 2, axis=1), score)


def test_start_search_scores_each_candidate_at_its_best_offset() -> None:
    """initialise.best_phase (track-kp's 345ca04 took heading_check's searched start): at the
    walking line's point (reach 0) it picks the swapped legs, with ground offsets the right ones."""
    from problems.track.initialise import Guess, best_phase

    guess = Guess(position=(1.0, 2.0), heading=0.3, speed_kmh=5.0)
    prior, likelihood, rng = _PointPrior(), _PeakedLikelihood(guess.position), np.random.default_rng(0)
    plain = best_phase(prior, likelihood, guess, rng, reach_m=0.0)
    assert (plain.phase, plain.stance_left, plain.position) == (0.375, True, (1.0, 2.0))  # the swapped legs
    found = best_phase(prior, likelihood, guess, rng, reach_m=0.4, steps=9)
    assert (found.phase, found.stance_left) == (0.375, False)
    assert found.position == pytest.approx((1.2, 1.9), abs=1e-12)
    assert (found.heading, found.speed_kmh) == (0.3, 5.0)


def test_heel_strikes_are_the_downward_crossings_near_the_lowest_height() -> None:
    from problems.track.heading_check import heel_strikes

    t = np.arange(90) / 30.0
    z = 0.05 + 0.1 * np.maximum(np.sin(2 * np.pi * t), 0)  # down from t = 0.5 s of each 1-s cycle
    # z within 3 cm of its lowest value 0.05 where sin <= 0.3, coming down: t > 0.5 - asin(0.3) / 2 pi
    # = 0.452 s, i.e. from frame 14 (0.467 s) of each 30-frame cycle
    assert heel_strikes(z) == [14, 44, 74]
    assert heel_strikes(np.full(10, 0.04)) == []  # always down: no strike within the run
