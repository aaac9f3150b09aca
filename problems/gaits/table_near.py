"""One more mesh level for a near miss of the ladder retry stage (issue 16 items 1 and 2).

``strategy.refine`` refines a converged optimum while its transcription's first state
re-simulates worse than ``TRANSCRIPTION_TOL`` (1e-4) and stops as soon as it does not;
the judge then also wants the exact orbit (the fixed point polished from that state)
within 1e-4 of the transcription. Session 14's ladders at +4.3 deg converged at three
points with the transcription within the gate on 81 intervals and the exact orbit just
outside it: 6 km/h 0.8 m (transcription 7.6e-05, orbit 1.19e-04 away), 6.5 km/h 0.8 m
(8.2e-05, 1.32e-04) and 7 km/h 0.8 m (8.5e-05, 1.42e-04). Such an optimum is solved once
more on ``REFINE_FACTOR`` times the intervals, warm from it (at most ``WARM_MAX_ITER``
iterations), as long as that mesh is one the table's stored optima use (at most the
stage's ``--refinements`` levels above the table's intervals, default ``MAX_REFINEMENTS``,
at most ``STORED_REFINEMENTS``: ``table_ladder.source_optimum`` reads them back), and
judged with the same gates. The gates are not loosened: the finer optimum is the table's
gait only if it passes all of them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ocp.resample import resample_guess
from ocp.solve import SolverOptions
from problems.gaits.judge import TRANSCRIPTION_TOL, Gait, judge
from problems.gaits.strategy import (MAX_REFINEMENTS, MAX_RESTORATIONS, REFINE_FACTOR, WARM_MAX_ITER, WARM_OPTIONS,
                                     cached_solver, nlp_parameters)


STORED_REFINEMENTS = MAX_REFINEMENTS + 1
"""Deepest refinement level (above the table's intervals) of an optimum the ladder stage
stores: 54 -> 81 -> 122 -> 183 intervals on the KW table. The +4.3 and -2.15 deg speed
chains found exact gaits on 183 intervals where the table's 122 did not reach
(``results/bench/gaits_reach.md``)."""


def finest(intervals: int, refinements: int = MAX_REFINEMENTS) -> int:
    """The finest mesh (intervals) of a table whose points have ``intervals``: its
    ``refinements``-th refinement (``REFINE_FACTOR`` times per level, rounded up)."""
    for _ in range(refinements):
        intervals = int(math.ceil(REFINE_FACTOR * intervals))
    return intervals


def orbit_distance(gait: Gait) -> float:
    """max |x0 - x_ocp| between the gait's exact orbit and the transcription's first state."""
    return float(np.max(np.abs(np.asarray(gait.x0) - np.asarray(gait.solution.values["X0"])[0])))


def near_refined(gait: Gait, max_intervals: int) -> tuple[Gait, str]:
    """(the gait on the next mesh if that one is solved, else ``gait``; a note for the
    row's evidence, '' when nothing was tried). Tried only for a failed gait whose NLP
    converged with its transcription within ``TRANSCRIPTION_TOL``, and only when the next
    mesh has at most ``max_intervals``."""
    request, intervals = gait.request, int(math.ceil(REFINE_FACTOR * gait.request.intervals))
    if gait.status == "solved" or not gait.solution.success or not gait.transcription_error <= TRANSCRIPTION_TOL \
            or intervals > max_intervals:
        return gait, ""
    finer = dataclasses.replace(request, nodes=intervals)          # (builds its model: only when tried)
    head = (f"; near miss on {request.intervals} intervals (exact orbit {orbit_distance(gait):.3g} from the "
            f"transcription, transcription error {gait.transcription_error:.2g}) solved on {finer.intervals} intervals")
    options = SolverOptions(max_iter=WARM_MAX_ITER, extra=dict(WARM_OPTIONS))
    problem, solver = cached_solver(finer, finer.intervals, options)
    guess = solver.nlp.layout.pack(resample_guess(gait.problem, gait.solution.values, problem))
    trial = solver.solve(guess, nlp_parameters(finer), math.inf, max_restorations=MAX_RESTORATIONS)
    if not trial.success:
        return gait, f"{head}: IPOPT {trial.status}, {trial.iterations} iterations"
    found = judge(finer, finer.build_model(), problem, trial)
    verdict = found.status if found.status == "solved" else f"{found.status} ({found.reason})"
    return (found if found.status == "solved" else gait), f"{head}: {verdict}, IPOPT {trial.status}"
