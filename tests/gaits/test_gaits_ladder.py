"""problems.gaits.ladder: the adaptive continuation ladder (direct jump first, halve after a
rejected rung, accept a rung only if its transcription re-simulates), on a small
Anthropomorphic Walker step NLP (trapezoidal, 16 intervals: about a second per solve)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ocp.solve import SolverOptions
from problems.gaits.judge import judge
from problems.gaits.ladder import MIN_FRACTION, between, ladder
from problems.gaits.request import GaitRequest
from problems.gaits.strategy import search, transcription_error

AW = GaitRequest(model="anthropomorphic", speed_kmh=4.0, step_length=0.6, method="trapezoidal", nodes=16)
GOAL = dataclasses.replace(AW, speed_kmh=4.4, step_length=0.64, slope_deg=-1.0)


@pytest.fixture(scope="module")
def start():
    found = search(AW, refinements=0)
    assert found[3].success, found[3].status
    return found


def test_between_is_linear_and_exactly_the_goal_at_the_end():
    half = between(AW, GOAL, 0.5)
    assert (half.speed_kmh, half.step_length, half.slope_deg) == pytest.approx((4.2, 0.62, -0.5))
    assert between(AW, GOAL, 1.0) is GOAL


def test_the_ladder_reaches_the_goal_and_every_accepted_rung_re_simulates(start):
    solution = start[3]
    result = ladder(GOAL, AW, solution.w, (solution.lam_g, solution.lam_x),
                    SolverOptions(max_iter=300, extra={"max_wall_time": 60.0}), step_tol=1.0)
    assert result.reached == 1.0 and result.found is not None
    request, model, problem, goal_solution = result.found
    assert (request.speed_kmh, request.step_length, request.slope_deg) == (4.4, 0.64, -1.0)
    assert goal_solution.success
    for rung in result.rungs:
        assert rung.accepted == (rung.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
                                 and rung.transcription_error <= 1.0)
    # the returned goal solution is the one the last rung measured, judged as the table judges
    assert transcription_error(model, goal_solution) == pytest.approx(result.rungs[-1].transcription_error)
    assert judge(*result.found).request is request
    assert "ladder reached 1:" in result.evidence()


def test_after_a_rejected_jump_the_ladder_halves_then_doubles_to_the_goal(start, monkeypatch):
    """The direct jump's optimum rejected once (as a fake gait would be): the ladder tries
    half the way, accepts it, then the rest of the way (fractions 1, 1/2, 1)."""
    from problems.gaits import ladder as module
    calls = []

    def first_rejected(model, solution):
        calls.append(1)
        return math.inf if len(calls) == 1 else transcription_error(model, solution)
    monkeypatch.setattr(module, "transcription_error", first_rejected)
    solution = start[3]
    result = ladder(GOAL, AW, solution.w, (solution.lam_g, solution.lam_x),
                    SolverOptions(max_iter=300, extra={"max_wall_time": 60.0}), step_tol=1.0)
    assert [r.fraction for r in result.rungs] == [1.0, 0.5, 1.0]
    assert [r.accepted for r in result.rungs] == [False, True, True]
    assert result.reached == 1.0 and result.found[3].success


def test_rejected_rungs_halve_the_step_down_to_the_smallest(start):
    """With an acceptance no optimum can meet (transcription error <= -1), every rung is
    rejected: the fractions tried are 1, 1/2, ..., MIN_FRACTION, and nothing is reached."""
    solution = start[3]
    result = ladder(GOAL, AW, solution.w, (solution.lam_g, solution.lam_x),
                    SolverOptions(max_iter=300, extra={"max_wall_time": 60.0}), step_tol=-1.0)
    expected = [2.0 ** -k for k in range(int(round(-math.log2(MIN_FRACTION))) + 1)]
    assert [r.fraction for r in result.rungs] == pytest.approx(expected)
    assert result.reached == 0.0 and not any(r.accepted for r in result.rungs)
    assert result.found is not None and result.found[0] is GOAL    # the direct jump's solve, as it was


def test_an_iterate_of_another_nlp_is_refused(start):
    with pytest.raises(ValueError, match="does not fit"):
        ladder(GOAL, AW, np.zeros(3))


def test_max_step_bounds_every_rung(start):
    solution = start[3]
    result = ladder(GOAL, AW, solution.w, (solution.lam_g, solution.lam_x),
                    SolverOptions(max_iter=300, extra={"max_wall_time": 60.0}), step_tol=1.0, max_step=0.25)
    assert [r.fraction for r in result.rungs] == pytest.approx([0.25, 0.5, 0.75, 1.0])
    assert result.reached == 1.0
    with pytest.raises(ValueError, match="max_step"):
        ladder(GOAL, AW, solution.w, max_step=0.0)
