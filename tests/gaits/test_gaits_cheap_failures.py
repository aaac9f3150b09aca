"""Failures are cheap (issue 16 item 3, ``bench.gaits_failures``): a failed warm start at
its own point is not repeated as a 'continuation', nothing starts after the search's
budget, and the judge does not polish (stride-map Jacobian from the integrator's
sensitivities, chord-Newton strides) a gait that has already failed its gates."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ocp.solve import SolverOptions
from problems.gaits import judge as judge_module
from problems.gaits import strategy
from problems.gaits.judge import TRANSCRIPTION_TOL, judge
from problems.gaits.request import GaitRequest
from problems.gaits.strategy import search

AW = GaitRequest(model="anthropomorphic", speed_kmh=4.0, step_length=0.6, method="hermite-simpson", nodes=16)


@pytest.fixture(scope="module")
def optimum():
    found = search(AW, refinements=0)
    assert found[3].success, found[3].status
    return found


def _counting(monkeypatch) -> list:
    calls = []
    original = strategy.CappedSolver.solve

    def solve(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)
    monkeypatch.setattr(strategy.CappedSolver, "solve", solve)
    return calls


def test_a_failed_warm_start_at_its_own_point_is_not_repeated(optimum, monkeypatch):
    """Two IPOPT iterations cannot converge from a perturbed optimum: with the warm request
    at the same point the search stops after that one solve (the 'continuation' from the
    point to itself was the same solve again); from another point it continues."""
    w = optimum[3].w * 1.05
    short = SolverOptions(max_iter=2)
    calls = _counting(monkeypatch)
    same = search(AW, warm=w, warm_request=AW, options=short, cold_fallback=False, refinements=0)[3]
    assert not same.success and len(calls) == 1
    calls.clear()
    other = dataclasses.replace(AW, speed_kmh=4.2)
    search(AW, warm=w, warm_request=other, options=short, cold_fallback=False, refinements=0)
    assert len(calls) == 2                   # the direct solve, then the first continuation step (failed)


def test_nothing_starts_after_the_search_budget(optimum, monkeypatch):
    """A warm solve stopped by the search's wall-time budget is the search's answer: no
    continuation step and no cold start (whose coarse NLP alone took ~17 s to build on the
    KW table, for a solve that the spent budget stopped at once)."""
    calls = _counting(monkeypatch)
    spent = SolverOptions(extra={"max_wall_time": 1e-9})
    other = dataclasses.replace(AW, speed_kmh=4.2)
    found = search(AW, warm=optimum[3].w * 1.05, warm_request=other, options=spent, refinements=0)[3]
    assert found.status == "Maximum_WallTime_Exceeded" and len(calls) == 1


def test_the_judge_does_not_polish_a_gait_that_already_failed(optimum, monkeypatch):
    request, model, problem, solution = optimum
    polished = []
    original = judge_module.polish_fixed_point

    def polish(*args, **kwargs):
        polished.append(1)
        return original(*args, **kwargs)
    monkeypatch.setattr(judge_module, "polish_fixed_point", polish)
    solved = judge(request, model, problem, solution)
    assert solved.status == "solved" and len(polished) == 1 and solved.floquet.size
    # the same iterate with its first state moved by 1e-2: the transcription is off its stride
    values = dict(solution.values)
    values["X0"] = np.asarray(values["X0"]).copy()
    values["X0"][0] += 1e-2
    off = dataclasses.replace(solution, values=values)
    failed = judge(request, model, problem, off)
    assert failed.status == "failed" and len(polished) == 1          # not polished
    assert failed.transcription_error > TRANSCRIPTION_TOL
    assert failed.resim_error == failed.transcription_error and failed.floquet.size == 0
    assert "transcription re-simulates" in failed.reason and "re-simulation error" not in failed.reason
    # IPOPT not converged: failed whatever the orbit, not polished either
    not_converged = dataclasses.replace(solution, success=False, status="Maximum_Iterations_Exceeded")
    stopped = judge(request, model, problem, not_converged)
    assert stopped.status == "failed" and len(polished) == 1
    assert stopped.reason.startswith("NLP not solved") and stopped.transcription_error <= TRANSCRIPTION_TOL
