"""Gait searches in any units (issue 16 item 4): bounds and guesses in the model's own time
scale, no standing "gait", Garcia's simplest walker from its parameters alone, and every
limit cycle of it with its stability.

Garcia et al. (1998), slope 0.009 rad, g = L = 1 (time unit sqrt(L/g)): the stable cycle
has stance angle 0.2003, stance rate -0.1998, period 3.8825 and |multipliers| 0.589 (SPEC
§2); the second cycle (shooting, this package) has period 3.0961 and is unstable, its
largest |multiplier| 4.00.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from problems.cyclic_gaits import main as cyclic_main
from problems.gaits.candidates import find_gait
from problems.gaits.limit_cycles import (SAME_CYCLE_TOL, Cycle, distinct_cycles, find_all_cycles, reject_standing,
                                         windows)
from problems.gaits.request import GaitRequest

GARCIA_PARAMS = dict(foot_radius=0.0, leg_com=0.0, leg_mass=1e-7, leg_inertia=0.0, torso_inertia=0.0,
                     torso_mass=1.0, gravity=1.0)
GARCIA = dict(model="anthropomorphic", slope_deg=math.degrees(-0.009), speed_kmh=None, step_length=None,
              fixed_controls={"kappa": 0.0, "iota": 0.0}, params=GARCIA_PARAMS, nodes=40)


def test_period_bounds_and_guesses_follow_the_pendulum_period():
    """g = L = 1: bounds 0.1 and 1.5 pendulum periods (2 pi), guessed step 0.7 L in 0.25 of
    it; a human-sized walker (L = 1 m, g = 9.81) keeps its old bounds 0.2 s and 3.0 s
    (now 0.2006 s and 3.009 s); scaling L and g together changes nothing."""
    garcia = GaitRequest(**GARCIA)
    assert (garcia.min_period, garcia.max_period) == pytest.approx((0.2 * math.pi, 3.0 * math.pi))
    assert garcia.guess_step_length == pytest.approx(0.7)
    assert garcia.guess_step_length / (garcia.guess_speed_kmh / 3.6) == pytest.approx(0.5 * math.pi)
    human = GaitRequest(model="kneed")
    assert (human.min_period, human.max_period) == pytest.approx((0.2006, 3.009), abs=1e-3)
    big = GaitRequest(**{**GARCIA, "params": {**GARCIA_PARAMS, "leg_length": 2.0, "gravity": 2.0}})
    assert big.max_period == pytest.approx(garcia.max_period)
    assert big.guess_step_length == pytest.approx(1.4)
    assert garcia.min_step_length == pytest.approx(0.05)


def test_period_windows_cover_the_bounds():
    request = GaitRequest(**GARCIA)
    cuts = windows(request)
    assert cuts[0][0] == pytest.approx(request.min_period) and cuts[-1][1] == pytest.approx(request.max_period)
    assert all(a[1] == pytest.approx(b[0]) for a, b in zip(cuts[:-1], cuts[1:]))
    assert len(cuts) == 14


def test_bad_period_bounds_are_refused():
    with pytest.raises(ValueError, match="min period"):
        GaitRequest(**GARCIA, min_period=5.0, max_period=4.0)
    with pytest.raises(ValueError, match="max period must be a positive number"):
        GaitRequest(**GARCIA, max_period=-1.0)


def test_distinct_cycles_keep_one_per_cycle_by_period_preferring_the_nlp():
    """Cycles within SAME_CYCLE_TOL are one (the NLP-found one kept), others stay, sorted
    by period; None (nothing found in a window) is dropped."""
    def cycle(x, period, found_by):
        return Cycle(np.array(x, dtype=float), period, 0.4, 0.1, np.array([0.5]), 1e-12, "auto", found_by)
    long_shot = cycle([0.2, -0.2, -0.2, -0.18], 3.88, "shooting")
    long_nlp = cycle([0.2 + 0.5 * SAME_CYCLE_TOL, -0.2, -0.2, -0.18], 3.88, "nlp")
    short = cycle([0.19, -0.19, -0.2, -0.19], 3.10, "shooting")
    kept = distinct_cycles([long_shot, None, short, long_nlp])
    assert [c.period for c in kept] == [3.10, 3.88] and kept[1].found_by == "nlp"
    assert len(distinct_cycles([long_shot, cycle([0.2 + 2 * SAME_CYCLE_TOL, -0.2, -0.2, -0.18], 3.88, "nlp")])) == 2


@pytest.fixture(scope="module")
def garcia_from_the_cli(tmp_path_factory):
    """``python -m problems.cyclic_gaits --model anthropomorphic --limit-cycle`` with the
    parameters, the slope and kappa = iota = 0, nothing else (in process): its exit code,
    stdout and gait file. One search serves the CLI's, the gait's and the no-standing
    checks."""
    import contextlib
    import io

    from problems.gaits.gait_file import read_gait

    out = tmp_path_factory.mktemp("garcia") / "garcia"
    argv = ["--model", "anthropomorphic", "--limit-cycle", "--kappa", "0", "--iota", "0",
            "--slope", repr(math.degrees(-0.009)), "--out", str(out), "--no-plot"]
    for name, value in GARCIA_PARAMS.items():
        argv += ["--param", f"{name}={value}"]
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = cyclic_main(argv)
    return code, stdout.getvalue(), read_gait(out / "gait.h5")


@pytest.mark.slow
def test_standing_is_never_returned_as_a_gait(garcia_from_the_cli):
    """The human-scale guess (5 km/h, 0.7 m, period bound 3) in g = 1 units collapses onto
    the standing solution (step ~2e-8); it is rejected, and the search from the model's
    own scales walks instead."""
    human_guess = GaitRequest(**GARCIA, guess_speed_kmh=5.0, guess_step_length=0.7, max_period=3.0)
    gait = reject_standing(find_gait(human_guess))
    assert gait.status == "failed"
    if gait.step_length < human_guess.min_step_length:
        assert "standing" in gait.reason
    walked = garcia_from_the_cli[2]["attrs"]
    assert walked["status"] == "solved" and walked["step_length_m"] > 0.3


@pytest.mark.slow
def test_cli_finds_garcias_stable_gait_from_only_the_parameters(garcia_from_the_cli):
    """The CLI's gait (problems.gaits.limit_cycles.find_limit_cycle: the transcription from
    the model-scaled guess) is Garcia's stable one, and the CLI prints it so."""
    code, stdout, gait = garcia_from_the_cli
    assert code == 0 and gait["attrs"]["status"] == "solved", gait["attrs"]["reason"]
    assert gait["x0"][0] == pytest.approx(0.2003, abs=1e-3)
    assert gait["x0"][2] == pytest.approx(-0.1998, abs=1e-3)
    assert gait["attrs"]["period_s"] == pytest.approx(3.8825, abs=1e-3)
    multipliers = np.sort(np.hypot(gait["floquet"][:, 0], gait["floquet"][:, 1]))[::-1]
    assert multipliers[:2] == pytest.approx([0.589, 0.589], abs=0.01) and multipliers[0] < 1.0
    assert "period        3.882" in stdout and "stable (max |Floquet multiplier| 0.589" in stdout


@pytest.mark.slow
def test_all_cycles_finds_the_stable_and_the_unstable_cycle():
    """Two period windows (0.4-0.5 and 0.5-0.6 pendulum periods) of the all-cycles search:
    the unstable cycle of period 3.0961 (|multiplier| 4.00, found by shooting: the NLP's
    clearance excludes its armed mid-stance scuff) and the stable one of period 3.8825."""
    request = GaitRequest(**GARCIA)
    p = 2 * math.pi
    cycles = find_all_cycles(request, period_windows=[(0.4 * p, 0.5 * p), (0.5 * p, 0.6 * p)])
    assert [round(c.period, 3) for c in cycles] == [3.096, 3.882]
    short, long = cycles
    assert not short.stable and np.max(np.abs(short.multipliers)) == pytest.approx(4.00, abs=0.02)
    assert long.stable and np.max(np.abs(long.multipliers)) == pytest.approx(0.589, abs=0.01)
    assert long.x0[0] == pytest.approx(0.2003, abs=1e-3) and short.x0[0] == pytest.approx(0.1939, abs=1e-3)
    assert max(c.residual for c in cycles) < 1e-8
