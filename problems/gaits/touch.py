"""The touch retry of a converged gait whose transcription is off its own stride because
it grazes a knee limit mid-phase (issue 16 item 1, ``bench.gaits_exact``).

A knee sequence leaves a limit free in a phase; an optimum may still reach it at one
collocation point with zero slope (bent-contact's never-locked swing knee as the legs
pass, with the swing foot on the ground there too). Between the points the polynomial and
the exact flow dip through it, the simulator takes a knee strike ((4.6)) there that the
transcription does not have, and the transcription's first state re-simulates with an error
that more intervals barely reduce (4.8e-4 -> 2.0e-4 on 1.5 times the intervals at 4.5 km/h
0.8 m -4.3 deg). :func:`graze` finds such a strike in the exact flow; :func:`touch_retry`
re-solves the optimum with that phase split at the graze into a touch of the limit
(``ocp.hybrid.Phase.touched``: on the limit, the velocity into it removed, free after it),
so the event is part of the transcription, warm from the optimum resequenced. Times s,
angles rad.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ocp.hybrid import StepProblem, build_step_nlp
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import Solution, SolverOptions
from ocp.stride import NoHeelStrike, stride
from problems.gaits.request import GaitRequest
from problems.gaits.strategy import (DEADLINE, MAX_RESTORATIONS, WARM_MAX_ITER, WARM_OPTIONS, CappedSolver,
                                     _cap, nlp_parameters)
from problems.gaits.swing_lock import resequenced, touch_problem, touch_split

EDGE_S = 2e-3
"""A limit strike of the exact flow within this time (s) of a phase end is the phase's own
event (a designed knee strike, the heel strike), not a graze."""


def graze(model, problem: StepProblem, solution: Solution) -> int | None:
    """The index of a knee limit that the exact flow from the transcription's first state
    strikes inside a phase where the transcription leaves it free (more than ``EDGE_S``
    from the phase's ends), or None."""
    values = solution.values
    ends = np.cumsum([float(np.asarray(values[f"T{i}"]).squeeze()) for i in range(len(problem.phases))])
    x_ocp, p = np.asarray(values["X0"])[0], np.asarray(values["P"]).ravel()
    try:
        flow = stride(model, x_ocp, p, t_max=3 * float(ends[-1]) + 1.0)
    except (NoHeelStrike, RuntimeError):
        return None
    starts = np.concatenate([[0.0], ends[:-1]])
    for event in flow.trajectory.events:
        if not event.kind.startswith("limit:"):
            continue
        j = list(model.limit_names).index(event.kind.split(":", 1)[1])
        i = min(int(np.searchsorted(ends, event.time)), len(ends) - 1)
        if not problem.phases[i].locked[j] and min(event.time - starts[i], ends[i] - event.time) > EDGE_S:
            return j
    return None


def touch_retry(request: GaitRequest, model, problem: StepProblem, solution: Solution,
                options: SolverOptions) -> tuple[StepProblem, Solution] | None:
    """(the touch problem, its solution) re-solved from ``solution`` when :func:`graze`
    finds a limit strike of the exact flow inside a phase that leaves the limit free, else
    None. One warm solve (at most ``WARM_MAX_ITER`` iterations, within the budget of
    ``options``, a deadline included); its NLP is built for the point (the split depends on
    the optimum), 4-10 s for the Kneed Walker on 54 intervals."""
    limit = graze(model, problem, solution)
    if limit is None:
        return None
    modes, fractions = touch_split(problem, solution.values, limit=limit)
    target = touch_problem(request, problem.intervals, modes, fractions)
    extra = {k: v for k, v in {**WARM_OPTIONS, **options.extra}.items() if k not in ("max_wall_time", DEADLINE)}
    warm = dataclasses.replace(options, max_iter=min(options.max_iter, WARM_MAX_ITER), extra=extra)
    nlp = build_step_nlp(target)
    solver = CappedSolver(nlp, exact_derivatives(nlp), warm)
    guess = nlp.layout.pack(resequenced(problem, solution.values, target, fractions))
    return target, solver.solve(guess, nlp_parameters(request), _cap(options), max_restorations=MAX_RESTORATIONS)
