"""More mesh levels for a near miss of the ladder retry stage (issue 16 items 1 and 2).

``strategy.refine`` refines a converged optimum while its transcription's first state
re-simulates worse than ``TRANSCRIPTION_TOL`` (1e-4) and stops as soon as it does not;
the judge then also wants the exact orbit (the fixed point polished from that state)
within 1e-4 of the transcription. Session 14's ladders at +4.3 deg converged at three
points with the transcription within the gate on 81 intervals and the exact orbit just
outside it: 6 km/h 0.8 m (transcription 7.6e-05, orbit 1.19e-04 away), 6.5 km/h 0.8 m
(8.2e-05, 1.32e-04) and 7 km/h 0.8 m (8.5e-05, 1.42e-04). Such an optimum is solved once
more on ``REFINE_FACTOR`` times the intervals (and again while the finer one is a near miss too), warm from it (at most ``WARM_MAX_ITER``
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
    """(the first solved gait on a finer mesh, else ``gait``; a note for the row's
    evidence, '' when nothing was tried). A failed gait whose NLP converged with its
    transcription within ``TRANSCRIPTION_TOL`` is solved once more on the next mesh, warm
    from it, and so on while the finer one is such a near miss too, on meshes of at most
    ``max_intervals``. (Session 15: 6 km/h 0.6 m +4.3 deg, orbit 4.97e-04 from the
    transcription on 54 intervals, 2.76e-04 on 81, stopped there at one level.)"""
    notes, current = [], gait
    while True:
        found, note = _next_level(current, max_intervals)
        notes.append(note)
        if found is None or found.status == "solved":
            return (gait if found is None else found), "".join(notes)
        current = found


def _next_level(gait: Gait, max_intervals: int) -> tuple[Gait | None, str]:
    """(the judged optimum on the next mesh, None if it was not tried or did not converge;
    its note) of a near miss ``gait`` (:func:`near_refined`)."""
    request, intervals = gait.request, int(math.ceil(REFINE_FACTOR * gait.request.intervals))
    if intervals > max_intervals or gait.status == "solved" or not gait.solution.success \
            or not gait.transcription_error <= TRANSCRIPTION_TOL:
        return None, ""
    finer = dataclasses.replace(request, nodes=intervals)          # (builds its model: only when tried)
    head = (f"; near miss on {request.intervals} intervals (exact orbit {orbit_distance(gait):.3g} from the "
            f"transcription, transcription error {gait.transcription_error:.2g}) solved on {finer.intervals} intervals")
    options = SolverOptions(max_iter=WARM_MAX_ITER, extra=dict(WARM_OPTIONS))
    problem, solver = cached_solver(finer, finer.intervals, options)
    guess = solver.nlp.layout.pack(resample_guess(gait.problem, gait.solution.values, problem))
    trial = solver.solve(guess, nlp_parameters(finer), math.inf, max_restorations=MAX_RESTORATIONS)
    if not trial.success:
        return None, f"{head}: IPOPT {trial.status}, {trial.iterations} iterations"
    found = judge(finer, finer.build_model(), problem, trial)
    verdict = found.status if found.status == "solved" else f"{found.status} ({found.reason})"
    return found, f"{head}: {verdict}, IPOPT {trial.status}"
