"""ocp.hybrid's torque margin: a knee limit locked in a phase is held by tau_v >=
``torque_margin`` at the phase's points more than ``LIMIT_MARGIN_EDGE`` intervals from
both of its ends (tau_v >= 0 at the ends, where the release and the knee strike are), 0
(unbounded below by anything else) for the limits the phase leaves free; the NLP's bounds
on the limit torques W carry exactly these values; and the gait search sets it."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.walkers import KneedWalker
from ocp.hybrid import LIMIT_MARGIN_EDGE, Phase, StepProblem, build_step_nlp, step_layout, torque_lower_bounds
from ocp.transcription import Radau
from problems.gaits.request import GaitRequest
from problems.gaits.step import TORQUE_MARGIN, step_problem

MARGIN = 1e-3
STANCE, SWING = 0, 1
STRIKE_RELEASE = (Phase((True, False), 8), Phase((True, True), 3), Phase((False, True), 6))


@pytest.fixture(scope="module")
def kw():
    return KneedWalker()


def _problem(model, margin=MARGIN):
    bounds = {c: (0.0, 1.0) for c in model.control_names}
    return StepProblem(model=model, method=Radau(3), phases=STRIKE_RELEASE, control_bounds=bounds,
                       torque_margin=margin)


def test_margin_inside_locked_phases_only(kw):
    problem = _problem(kw)
    edge = LIMIT_MARGIN_EDGE * 3  # Radau-3: 3 points per interval
    first = torque_lower_bounds(problem, 0, problem.method.n_points(8))
    assert np.all(first[:edge + 1, STANCE] == 0.0) and np.all(first[-(edge + 1):, STANCE] == 0.0)
    assert np.all(first[edge + 1:-(edge + 1), STANCE] == MARGIN)
    assert np.all(first[:, SWING] == 0.0)                        # free in phase 0
    assert np.all(torque_lower_bounds(problem, 1, problem.method.n_points(3)) == 0.0)  # 3 intervals: all edge
    last = torque_lower_bounds(problem, 2, problem.method.n_points(6))
    assert np.all(last[:, STANCE] == 0.0)
    assert np.all(last[edge + 1:-(edge + 1), SWING] == MARGIN) and last[edge, SWING] == 0.0
    assert np.all(torque_lower_bounds(_problem(kw, 0.0), 0, problem.method.n_points(8)) == 0.0)


def test_nlp_bounds_on_the_limit_torques_carry_it(kw):
    problem = _problem(kw)
    layout = build_step_nlp(problem).layout
    lbw = layout.bounds()[0]
    lower = layout.unpack(lbw)
    for i, phase in enumerate(STRIKE_RELEASE):
        W = np.asarray(lower[f"W{i}"])
        assert np.array_equal(W, torque_lower_bounds(problem, i, W.shape[0]))
    assert np.count_nonzero(lbw == MARGIN) > 0
    assert np.count_nonzero(step_layout(_problem(kw, 0.0)).bounds()[0] == MARGIN) == 0


def test_gait_search_problems_use_the_margin(kw):
    request = GaitRequest(model="kneed", speed_kmh=5.0, step_length=0.7, knee_sequence="strike-release",
                          method="radau3", nodes=20)
    assert step_problem(request, kw, 20).torque_margin == TORQUE_MARGIN > 0
