"""The step NLP of a gait request and its initial guess: one periodic step from just after
a heel strike to just before the next (:class:`ocp.hybrid.StepProblem`), with the
walker's control bounds, cost and phases, and the walker's heuristic guess."""

from __future__ import annotations

import numpy as np

from ocp.hybrid import StepProblem
from ocp.solve import Solution
from ocp.transcription import method_from_name
from problems.gaits.request import GaitRequest, targets

LIMIT_MARGIN = 1e-3
"""Distance (rad) a knee limit that is free in a phase, and locked in another, keeps from
its boundary inside the phase (``ocp.hybrid.StepProblem.limit_margin``, which says where it
does not apply): optima that graze the limit mid-swing re-simulate with a knee strike
there (a fake orbit) without it. 1e-3 rad (0.06 deg) is
far above the dip between collocation points and the transcription's state error (both
<= 1e-5 on the KW table's meshes) and far below anything that changes a gait."""


TORQUE_MARGIN = 1e-3
"""Least constraint torque (N m) holding a locked knee inside its phase
(``ocp.hybrid.StepProblem.torque_margin``): an optimum whose holding torque touches zero
mid-phase re-simulates with a release and a knee strike there. 1e-3 N m is far above the
transcription's torque error and far below the walker's torques (0.1-1 N m)."""


def step_problem(request: GaitRequest, model, intervals: int) -> StepProblem:
    """The transcribed problem for ``request`` with ``intervals`` in total."""
    bounds = dict(request.walker.control_bounds)
    for name, value in request.fixed_controls.items():
        bounds[name] = (value, value)
    return request.walker.step_problem(
        request.knee_sequence, intervals, request.limit_cycle,
        model=model, method=method_from_name(request.method), control_bounds=bounds,
        duration_bounds=(request.min_period, request.max_period),
        target_speed=request.speed_kmh is not None, target_step_length=request.step_length is not None,
        min_step_length=request.min_step_length if request.speed_kmh is None else 0.0,
        limit_margin=LIMIT_MARGIN, torque_margin=TORQUE_MARGIN,
    )


def initial_guess(request: GaitRequest, model, problem: StepProblem) -> dict[str, np.ndarray]:
    """A symmetric, human-like guess: legs scissor through the step at constant rate,
    controls at the walker's guess (fixed ones at their values)."""
    speed, length = targets(request)
    duration = length / speed
    controls = {**request.walker.control_guess, **request.fixed_controls}
    guess = {"P": [[controls[c] for c in model.control_names]]}
    guess.update(request.walker.state_guess(model, problem, request.knee_sequence, length, duration))
    return guess


def stacked_times(problem: StepProblem, solution: Solution) -> np.ndarray:
    """Times (s) of the solution's points, phases concatenated."""
    times, start = [], 0.0
    for i, phase in enumerate(problem.phases):
        duration = float(np.asarray(solution.values[f"T{i}"]).squeeze())
        times.append(start + duration * problem.method.point_times(phase.intervals))
        start += duration
    return np.concatenate(times)
