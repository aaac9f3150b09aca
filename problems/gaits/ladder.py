"""An adaptive continuation ladder from a solved gait to a requested one (issue 16 item 2:
the retry of a table point whose direct warm start failed).

``strategy.search`` continues from a neighbour's optimum in a fixed number of equal steps
(slope steps of at most ``strategy.SLOPE_STEP_DEG``; two for a change of speed or step
length alone) and gives up at the first step that fails. The ladder instead tries the
whole way first (the direct warm solve; or rungs of at most ``max_step`` of the way), and
after a failed rung halves the step towards the goal, after an accepted one doubles it
again (at most to ``max_step`` and the goal), each rung warm
from the last accepted optimum and its multipliers, until it reaches the goal, the step
falls below ``min_fraction`` of the way, or the budget (``max_wall_time`` in the options'
``extra``, shared by all rungs as in ``search``, at most ``RUNG_SHARE`` of it per rung) is
spent.

A rung is accepted only if IPOPT converged AND its transcription re-simulates (one
adaptive stride from its first state, ``strategy.transcription_error``) within
``step_tol``: an optimum whose exact flow ends the step at once (the swing foot grazing
the ground as the legs pass: re-simulated speed ~1e-13 km/h, measured on the uphill speed
chains of ``bench.gaits_uphill``) converges but is no gait to continue from. The goal's
solve is returned as it is (converged or not); the caller judges it
(``problems.gaits.judge.judge``).

Speeds in km/h, step lengths in m, slopes in degrees (the CLI's units), times in s.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ocp.solve import Solution, SolverOptions
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.strategy import (DEADLINE, MAX_RESTORATIONS, WARM_MAX_ITER, WARM_OPTIONS, cached_solver,
                                     nlp_parameters, transcription_error, with_deadline)

MIN_FRACTION = 1.0 / 16.0
"""Smallest rung (fraction of the way from start to goal) the ladder tries."""
STEP_TOL = 1e-3
"""Largest transcription re-simulation error (rad, rad/s) of an accepted intermediate rung
(the judge's gate is 1e-4 at the goal; on 54 Radau-5 intervals solved KW gaits re-simulate
within 1e-5, fake ones ending the step at once by 0.05-10)."""
MAX_RUNGS = 24
"""Most solves of one ladder."""
RUNG_SHARE = 1.0 / 3.0
"""Largest share of the ladder's budget one rung may use (a failing direct jump that runs
to its iteration cap would otherwise leave nothing for the shorter rungs)."""


@dataclass(frozen=True)
class Rung:
    """One solve of a ladder: where (``fraction`` of the way; km/h, m, deg), what IPOPT
    said, its iterations and wall time (s), the transcription's re-simulation error
    (inf if it did not converge or has no heel strike) and whether it was accepted."""

    fraction: float
    speed_kmh: float | None
    step_length: float | None
    slope_deg: float
    status: str
    iterations: int
    wall_s: float
    transcription_error: float
    accepted: bool

    def text(self) -> str:
        where = ", ".join(f"{v:g} {u}" for v, u in ((self.speed_kmh, "km/h"), (self.step_length, "m"),
                                                    (self.slope_deg, "deg")) if v is not None)
        verdict = "accepted" if self.accepted else "rejected"
        return (f"{self.fraction:.3g} ({where}): {self.status}, {self.iterations} its, {self.wall_s:.1f} s, "
                f"transcription {self.transcription_error:.2g}, {verdict}")


@dataclass(frozen=True)
class LadderResult:
    """``found``: (request, model, step problem, solution) of the last solve AT the goal
    (None if the ladder never reached it); ``reached``: the largest accepted fraction;
    ``rungs``: every solve in order."""

    found: tuple | None
    reached: float
    rungs: tuple[Rung, ...]

    def evidence(self) -> str:
        """The rungs as one line (for a table row's evidence)."""
        return f"ladder reached {self.reached:.3g}: " + "; ".join(r.text() for r in self.rungs)


def between(start: GaitRequest, goal: GaitRequest, fraction: float) -> GaitRequest:
    """``goal`` with targets and slope ``fraction`` of the way from ``start``'s (exactly
    ``goal`` at 1)."""
    if fraction >= 1.0:
        return goal
    return dataclasses.replace(goal, slope_deg=start.slope_deg + fraction * (goal.slope_deg - start.slope_deg),
                               speed_kmh=_lerp(start.speed_kmh, goal.speed_kmh, fraction),
                               step_length=_lerp(start.step_length, goal.step_length, fraction))


def ladder(goal: GaitRequest, start: GaitRequest, warm: np.ndarray, duals: tuple[np.ndarray, np.ndarray] | None = None,
           options: SolverOptions = SolverOptions(max_iter=WARM_MAX_ITER), min_fraction: float = MIN_FRACTION,
           step_tol: float = STEP_TOL, max_step: float = 1.0,
           observe: Callable[[GaitRequest, Solution, Rung], None] | None = None) -> LadderResult:
    """Continue from ``start``'s optimum ``warm`` (the NLP iterate of the same structure:
    knee sequence, method, intervals; ``duals`` its (lam_g, lam_x), optional) to ``goal``
    (module docstring). ``options.extra['max_wall_time']`` (s) bounds the whole ladder;
    ``max_step``: the largest rung (fraction of the way; 1: the direct jump first).
    ``observe(request, solution, rung)`` is called after every rung (e.g. to read what
    binds at each rung's optimum)."""
    warm_options = dataclasses.replace(options, max_iter=min(options.max_iter, WARM_MAX_ITER),
                                       extra={**WARM_OPTIONS, **options.extra})
    # (the NLP is built before the budget starts: a build is no solve)
    if warm.shape[0] != cached_solver(goal, goal.intervals, warm_options)[1].nlp.w.shape[0]:
        raise ValueError("the warm iterate does not fit the goal's NLP (another knee sequence or mesh)")
    rung_cap = RUNG_SHARE * float(options.extra.get("max_wall_time", math.inf))
    options = with_deadline(options)
    warm_options = dataclasses.replace(warm_options, extra={**warm_options.extra, **options.extra})
    if not 0.0 < max_step <= 1.0:
        raise ValueError(f"max_step must be in (0, 1], got {max_step}")
    done, step, rungs, found = 0.0, max_step, [], None
    while done < 1.0 and len(rungs) < MAX_RUNGS and _left(options) > 0:
        fraction = min(1.0, done + step)
        request = between(start, goal, fraction)
        problem, solver = cached_solver(request, request.intervals, warm_options)
        t0 = time.perf_counter()
        solution = solver.solve(warm, nlp_parameters(request), max(min(_left(options), rung_cap), 1e-3), duals,
                                max_restorations=MAX_RESTORATIONS)
        wall = time.perf_counter() - t0
        model = request.build_model()
        error = transcription_error(model, solution) if solution.success else math.inf
        accepted = solution.success and error <= step_tol
        rungs.append(Rung(fraction, request.speed_kmh, request.step_length, request.slope_deg, solution.status,
                          solution.iterations, wall, error, accepted))
        if observe is not None:
            observe(request, solution, rungs[-1])
        if fraction >= 1.0:
            found = (request, model, step_problem(request, model, request.intervals), solution)
        if accepted:
            done, warm, duals = fraction, solution.w, (solution.lam_g, solution.lam_x)
            step = min(2.0 * step, max_step, 1.0 - done) if done < 1.0 else step
        else:
            step /= 2.0
            if step < min_fraction:
                break
    return LadderResult(found, done, tuple(rungs))


def _left(options: SolverOptions) -> float:
    """Seconds left of the ladder's budget (inf without one)."""
    return options.extra[DEADLINE] - time.perf_counter() if DEADLINE in options.extra else math.inf


def _lerp(a: float | None, b: float | None, f: float) -> float | None:
    return None if a is None or b is None else a + f * (b - a)

