"""How the step NLP of one concrete gait request is solved: a warm start from a
neighbour's iterate (tables), continuation of targets and slope from there, or a cold
start from the walker's heuristic guess (coarse grid and level ground first where the
walker asks for it)."""

from __future__ import annotations

import dataclasses
import math
from types import MappingProxyType

import numpy as np

from ocp.hybrid import StepProblem, build_step_nlp, resample_guess
from ocp.solve import Solution, Solver, SolverOptions
from problems.gaits.request import GaitRequest, targets
from problems.gaits.step import initial_guess, step_problem

SLOPE_STEP_DEG = 1.1
"""Largest slope change (deg) of one continuation step."""

COLD_CONTINUATION_MAX_ITER = 150
"""Iteration cap of each slope-continuation step of a cold search: from the solved gait
1.1 deg away a step converges in 12-60 iterations; one that needs more is heading for
infeasibility through IPOPT's restoration phase, at four times the cost per iteration
(strike-release at 4.3 deg: fails after 150 instead of 303 iterations, 26 s instead of 47)."""

WARM_OPTIONS = MappingProxyType({"warm_start_init_point": "yes", "mu_init": 1e-5, "warm_start_bound_push": 1e-9,
                                 "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9})


def search(request: GaitRequest, warm: np.ndarray | None = None, warm_request: GaitRequest | None = None,
           options: SolverOptions = SolverOptions(), cold_fallback: bool = True) -> tuple[object, StepProblem, Solution]:
    """Solve the NLP of one concrete request; returns (model, step problem, solution).

    ``warm`` is the iterate of a solved gait of the same problem structure (continuation
    in tables) and ``warm_request`` what it solved; if the direct warm solve fails, the
    targets and slope are moved from there to ``request`` in small steps. Without a warm
    start (or when the warm paths fail and ``cold_fallback``): ``_cold_solve`` from the
    heuristic guess (for a Kneed Walker on the coarse grid, level ground first, continued
    to the slope, then refined to the requested intervals).
    """
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    solution = None
    if warm is not None and warm.shape == (build_step_nlp(problem).layout.size,):
        solution = _warm_solve(request, model, problem, warm, options)
        if not solution.success and warm_request is not None:
            solution = _continue(warm_request, request, warm, options)
    if solution is None or (not solution.success and cold_fallback):
        solution = _cold_solve(request, model, problem, options)
    return model, problem, solution


def _warm_solve(request, model, problem, warm, options) -> Solution:
    nlp = build_step_nlp(problem)
    warm_options = dataclasses.replace(options, extra={**WARM_OPTIONS, **options.extra})
    return Solver(nlp, warm_options).solve(warm, np.array(targets(request)))


def _continue(start: GaitRequest, goal: GaitRequest, warm: np.ndarray, options) -> Solution:
    """Warm solves along a straight path from ``start``'s targets and slope to ``goal``'s."""
    steps = max(2, int(math.ceil(abs(goal.slope_deg - start.slope_deg) / SLOPE_STEP_DEG)))
    solution = None
    for k in range(1, steps + 1):
        f = k / steps
        between = dataclasses.replace(
            goal, slope_deg=start.slope_deg + f * (goal.slope_deg - start.slope_deg),
            speed_kmh=_lerp(start.speed_kmh, goal.speed_kmh, f), step_length=_lerp(start.step_length, goal.step_length, f))
        model = between.build_model()
        solution = _warm_solve(between, model, step_problem(between, model, between.intervals), warm, options)
        if not solution.success:
            return solution
        warm = solution.w
    return solution


def _lerp(a: float | None, b: float | None, f: float) -> float | None:
    return None if a is None or b is None else a + f * (b - a)


def _cold_solve(request, model, problem, options) -> Solution:
    """Solve from the heuristic guess. A walker with ``coarse_intervals`` (the Kneed
    Walker) is solved on the coarse grid first (with ``cold_from_level``: on level ground,
    then continued to the slope there, where each solve is cheap) and refined once to the
    requested intervals. (Starting the refinement with a small barrier
    parameter saves iterations but can land in a worse local optimum: on level ground the
    strike-release gait then costs 0.0646 instead of 0.0636.)"""
    coarse_intervals = request.walker.coarse_intervals
    if coarse_intervals is not None and problem.intervals > coarse_intervals:
        coarse_request = dataclasses.replace(request, nodes=coarse_intervals)
        coarse_model = coarse_request.build_model()
        coarse = step_problem(coarse_request, coarse_model, coarse_intervals)
        first = _cold_solve(coarse_request, coarse_model, coarse, options)
        if not first.success:
            return first
        nlp = build_step_nlp(problem)
        return Solver(nlp, options).solve(nlp.layout.pack(resample_guess(coarse, first.values, problem)),
                                          np.array(targets(request)))
    if request.walker.cold_from_level and request.slope_deg != 0.0:
        level = dataclasses.replace(request, slope_deg=0.0)
        level_model = level.build_model()
        first = _cold_solve(level, level_model, step_problem(level, level_model, level.intervals), options)
        stepping = dataclasses.replace(options, max_iter=min(options.max_iter, COLD_CONTINUATION_MAX_ITER))
        return _continue(level, request, first.w, stepping) if first.success else first
    nlp = build_step_nlp(problem)
    return Solver(nlp, options).solve(nlp.layout.pack(initial_guess(request, model, problem)),
                                      np.array(targets(request)))
