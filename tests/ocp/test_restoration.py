"""ocp.restoration.RestorationWatch: IPOPT's restoration-phase entries are counted (the
callback is called once more, with the iterate unchanged, when IPOPT enters it) and a
solve is stopped at the n-th entry or at a deadline, restoration iterations included."""

from __future__ import annotations

import time

import numpy as np

from ocp.restoration import DEADLINE_EXCEEDED, RESTORATIONS_EXCEEDED
from ocp.solve import SolverOptions
from problems.gaits.request import GaitRequest
from problems.gaits.step import initial_guess, step_problem
from problems.gaits.strategy import cached_solver, nlp_parameters

AW = GaitRequest(model="anthropomorphic", speed_kmh=4.0, step_length=0.6, method="trapezoidal", nodes=16)
RESTO = SolverOptions(extra={"start_with_resto": "yes"})


def _solver_and_guess():
    problem, solver = cached_solver(AW, AW.intervals, RESTO)
    return solver, solver.nlp.layout.pack(initial_guess(AW, AW.build_model(), problem))


def test_the_first_restoration_entry_is_counted_and_stops_the_solve():
    solver, guess = _solver_and_guess()
    stopped = solver.solve(guess, nlp_parameters(AW), max_restorations=1)
    assert not stopped.success and stopped.status == RESTORATIONS_EXCEEDED
    assert stopped.iterations <= 1
    free = solver.solve(guess, nlp_parameters(AW), max_restorations=2)     # one entry only: runs on
    assert free.status != RESTORATIONS_EXCEEDED and free.iterations > 10
    _, watch = solver.instance()
    assert watch.entries == 1 and watch.boundaries in (1, 2)               # entered (and left, if it did)


def test_the_watch_stops_at_its_deadline_inside_restoration():
    solver, guess = _solver_and_guess()
    _, watch = solver.instance()
    watch.arm(None, time.perf_counter() - 1.0)
    instance, _ = solver.instance()
    result = instance.solve(guess, np.asarray(nlp_parameters(AW)))
    assert result.status == "User_Requested_Stop" and watch.stop_status == DEADLINE_EXCEEDED
    assert result.iterations <= 1
