"""Deeper mesh refinement of a speed-chain step the package's search leaves just outside
the table's gates (``bench.gaits_reach --deep N``).

``find_gait`` refines a converged optimum at most ``MAX_REFINEMENTS`` times, and only while
its transcription re-simulates worse than 1e-4; on the +4.3 deg chains (session 14,
``results/bench/gaits_reach.md``) several optima end there with the exact orbit 1.1-1.5e-4
from the transcription (gate 1e-4) on 81-122 intervals, a gap more intervals may close.
:func:`refined_row` runs ``find_gait`` and then, while its gait fails the judge, its NLP
converged and its transcription error is below ``REFINE_BELOW``, re-solves it on
``REFINE_FACTOR`` times the intervals from its optimum interpolated (the package's own
refinement step, ``problems.gaits.strategy.refine``, applied unconditionally), judged by
the table's gates, at most ``deep`` more times."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from bench.gaits_uphill import REFINE_BELOW
from ocp.resample import resample_guess
from ocp.solve import Solution, SolverOptions
from problems.gaits.candidates import find_gait
from problems.gaits.judge import Gait, judge
from problems.gaits.request import GaitRequest
from problems.gaits.strategy import (MAX_RESTORATIONS, REFINE_FACTOR, WARM_MAX_ITER, WARM_OPTIONS, cached_solver,
                                     nlp_parameters)

CAP_S = 300.0
"""Wall-time cap (s) of one deeper refinement solve."""


def finer(gait: Gait) -> Gait:
    """``gait``'s optimum re-solved on ``REFINE_FACTOR`` times its intervals, warm from its
    interpolation, and judged."""
    request = dataclasses.replace(gait.request, nodes=int(math.ceil(REFINE_FACTOR * gait.problem.intervals)))
    options = SolverOptions(max_iter=WARM_MAX_ITER, extra=dict(WARM_OPTIONS))
    problem, solver = cached_solver(request, request.intervals, options)
    guess = solver.nlp.layout.pack(resample_guess(gait.problem, gait.solution.values, problem))
    solution = solver.solve(guess, nlp_parameters(request), CAP_S, max_restorations=MAX_RESTORATIONS)
    return judge(request, request.build_model(), problem, solution)


def refined_row(request: GaitRequest, solution: Solution, deep: int = 0) -> dict:
    """The package's search from ``solution`` (``find_gait``) and up to ``deep`` deeper
    refinements (:func:`finer`) while the gait fails with a converged NLP and a
    transcription error below ``REFINE_BELOW``: status, reason, intervals, cost,
    transcription error, max |Floquet multiplier| of the last gait, and ``deeper``, the
    deeper refinements made."""
    gait = find_gait(request, warm=solution.w, warm_request=request, warm_duals=(solution.lam_g, solution.lam_x))
    made = 0
    while made < deep and gait.status != "solved" and gait.solution.success and \
            gait.transcription_error < REFINE_BELOW:
        trial = finer(gait)
        if not trial.solution.success:        # keep the last converged level
            break
        gait, made = trial, made + 1
    return dict(status=gait.status, reason=gait.reason, intervals=gait.request.intervals, cost=float(gait.solution.cost),
                transcription_error=gait.transcription_error, deeper=made,
                max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None)
