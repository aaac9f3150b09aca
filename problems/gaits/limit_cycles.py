"""Limit cycles of a walker with every control fixed: the one a search returns, and all of
them for ``--all-cycles``, each with its stability.

With fixed controls a periodic step is an isolated fixed point of the stride map, but a
model may have several (Garcia et al. 1998: the simplest walker on a 0.009 rad slope has
a stable cycle of period 3.8825 and an unstable one of period 3.0961, in time units
sqrt(L/g)), and the periodic "step" of length zero (standing still) satisfies the same
constraints. So:

* every search is in the model's own units (periods in pendulum periods
  P = 2 pi sqrt(L/g), lengths in leg lengths; see :mod:`problems.gaits.request`);
* a result whose step is shorter than ``GaitRequest.min_step_length`` is *standing* and is
  rejected (status ``failed``), never returned as a gait;
* to find every cycle, the admissible periods [min_period, max_period] are cut into
  windows of ``WINDOW_FRACTION`` P; per window the step NLP is solved with its period
  confined to the window (guess at the window's centre) and judged by re-simulation on
  the exact hybrid stride map (:func:`problems.gaits.judge.judge`); where it fails, its
  last iterate seeds Newton's method on the exact stride map (:func:`window_cycle`).
  Cycles whose exact initial states agree within ``SAME_CYCLE_TOL`` are one.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from dynamics.walkers.params import pendulum_period
from ocp.hybrid import build_step_nlp
from ocp.solve import Solver, SolverOptions
from ocp.stride import NoHeelStrike, Stride, floquet_multipliers, held_limit_rows, stride, stride_jacobian
from problems.gaits.candidates import candidate_requests, find_gait
from problems.gaits.judge import RESIM_STEPS_PER_PERIOD, Gait, judge
from problems.gaits.request import KMH, GaitRequest, targets
from problems.gaits.step import initial_guess, step_problem

WINDOW_FRACTION = 0.1
"""Width of one period window of the all-cycles search, in pendulum periods."""
SAME_CYCLE_TOL = 1e-5
"""Largest difference (any component of the exact x0) between two results of one cycle."""
SHOOTING_TOL = 1e-9
"""Largest stride-map residual max |S(x0) - x0| of a cycle found by shooting."""
SHOOTING_ITERATIONS = 12
"""Newton iterations of the shooting refinement."""
JACOBIAN_METHOD = "differences"
"""Stride-map Jacobian of the shooting refinement and its multipliers: central
differences of re-simulations (robust where the stride map is only piecewise smooth)."""


def reject_standing(gait: Gait) -> Gait:
    """``gait`` with status 'failed' if its step is shorter than the request's
    ``min_step_length`` (the standing solution), else unchanged."""
    shortest = gait.request.min_step_length
    length = gait.resim_step_length if math.isfinite(gait.resim_step_length) else gait.step_length
    if gait.status != "solved" or length >= shortest:
        return gait
    reason = f"standing, not walking: step length {length:.3g} m < {shortest:.3g} m"
    return dataclasses.replace(gait, status="failed", reason=reason)


def windows(request: GaitRequest) -> list[tuple[float, float]]:
    """The period windows (s) covering [min_period, max_period], ``WINDOW_FRACTION``
    pendulum periods wide (the last one may be narrower)."""
    width = WINDOW_FRACTION * pendulum_period(request.walker.build_params(math.radians(request.slope_deg), request.params))
    edges = np.arange(request.min_period, request.max_period, width).tolist() + [request.max_period]
    return [(lo, hi) for lo, hi in zip(edges[:-1], edges[1:]) if hi - lo > 1e-9 * width]


@dataclass(frozen=True)
class Cycle:
    """One limit cycle: exact initial state ``x0`` just after heel strike (a fixed point of
    the stride map to ``residual``, max-norm), its period (s), step length (m), speed
    (m/s), Floquet multipliers (largest magnitude first), the knee sequence it was searched
    with, and how it was found: ``'nlp'`` (the step NLP converged and the judge accepted
    it; ``gait`` is that gait) or ``'shooting'`` (Newton on the stride map from the NLP's
    last iterate, for a cycle the transcription excludes; see :func:`window_cycle`)."""

    x0: np.ndarray
    period: float
    step_length: float
    speed: float
    multipliers: np.ndarray
    residual: float
    knee_sequence: str
    found_by: str
    gait: Gait | None = None

    @property
    def stable(self) -> bool:
        return bool(self.multipliers.size) and bool(np.max(np.abs(self.multipliers)) < 1.0)

    @classmethod
    def from_gait(cls, gait: Gait) -> "Cycle":
        return cls(gait.x0, gait.resim.period, gait.resim_step_length, gait.resim_speed, gait.floquet,
                   gait.resim_error, gait.request.knee_sequence, "nlp", gait)


def window_cycle(request: GaitRequest, window: tuple[float, float],
                 options: SolverOptions = SolverOptions()) -> Cycle | None:
    """The cycle found from the centre of the period ``window`` (s), or None.

    The step NLP is solved with its period confined to the window (guess at the window's
    centre). If it converges and the judge accepts the gait (standing rejected), that is
    the cycle. Otherwise the NLP's last iterate seeds Newton's method on the exact stride
    map (held knee limits kept): this finds cycles just
    outside the window and cycles the transcription cannot represent, e.g. the short-period
    cycle of Garcia's walker, whose swing leg scuffs the ground at mid-stance after the
    stance leg has passed the vertical, so its heel-strike guard is negative while armed
    (the NLP's ``when_armed`` clearance forbids that; the simulator, like Garcia et al.,
    ignores the scuff). Accepted when the residual is at most ``SHOOTING_TOL``, the step is
    walking and the period lies in the request's bounds. ``request`` must be concrete (one
    knee sequence) and a limit-cycle request."""
    lo, hi = window
    period = 0.5 * (lo + hi)
    guessed = dataclasses.replace(request, guess_speed_kmh=request.guess_step_length / period / KMH)
    model = guessed.build_model()
    problem = dataclasses.replace(step_problem(guessed, model, guessed.intervals), duration_bounds=(lo, hi))
    nlp = build_step_nlp(problem)
    solution = Solver(nlp, options).solve(nlp.layout.pack(initial_guess(guessed, model, problem)),
                                          np.array(targets(guessed)))
    gait = reject_standing(judge(request, model, problem, solution))
    if gait.status == "solved":
        return Cycle.from_gait(gait)
    return _shoot(request, model, np.asarray(solution.values["X0"])[0], gait.controls)


def _shoot(request: GaitRequest, model, x_start: np.ndarray, controls: dict[str, float]) -> Cycle | None:
    """Newton on the stride map from ``x_start``; the cycle if it converges and is a
    walking step within the request's period bounds (see window_cycle)."""
    p = model.control_vector(controls)
    options = {"t_max": 2.0 * request.max_period, "max_step": request.max_period / RESIM_STEPS_PER_PERIOD}
    try:
        x, s, error = newton_cycle(model, x_start, p, **options)
        if not (error <= SHOOTING_TOL and s.step_length >= request.min_step_length
                and request.min_period <= s.period <= request.max_period):
            return None
        jacobian = stride_jacobian(model, x, p, constraints=held_limit_rows(model, x), method=JACOBIAN_METHOD,
                                   **horizon(s.period))
    except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError):
        return None
    return Cycle(x, s.period, s.step_length, s.step_length / s.period, floquet_multipliers(jacobian),
                 error, request.knee_sequence, "shooting")


def horizon(period: float) -> dict[str, float]:
    """Simulation options for the stride map of a step of about ``period`` s, as the judge
    uses them: ``t_max`` 3 periods + 1 s, and ``max_step`` a 1/RESIM_STEPS_PER_PERIOD of
    the period so the integrator cannot step over a brief grazing touch of a knee limit."""
    return {"t_max": 3.0 * period + 1.0, "max_step": period / RESIM_STEPS_PER_PERIOD}


def newton_cycle(model, x_start: np.ndarray, p: np.ndarray, tol: float = SHOOTING_TOL,
                 iterations: int = SHOOTING_ITERATIONS, **options) -> tuple[np.ndarray, Stride, float]:
    """Newton's method on S(x) - x = 0 from ``x_start`` with controls ``p``: Jacobian by
    ``JACOBIAN_METHOD`` within the subspace of the knee limits held at each iterate, only
    steps that lower the max-norm residual kept (a step that reaches no heel strike ends
    the iteration); ``options`` go to the simulations (e.g. :func:`horizon`). Returns
    (x, stride from x, residual); raises ``NoHeelStrike`` or ``RuntimeError`` when the
    simulations from ``x_start`` itself do."""
    x = np.asarray(x_start, dtype=float)
    s = stride(model, x, p, **options)
    for _ in range(iterations):
        residual = s.x_plus - x
        if np.max(np.abs(residual)) <= tol:
            break
        constraints = held_limit_rows(model, x)
        basis = _subspace(constraints, len(x))
        jacobian = stride_jacobian(model, x, p, constraints=constraints, method=JACOBIAN_METHOD, **options)
        trial_x = x - basis @ np.linalg.solve(jacobian - np.eye(basis.shape[1]), basis.T @ residual)
        try:
            trial = stride(model, trial_x, p, **options)
        except NoHeelStrike:  # the step left the basin: keep the best so far
            break
        if np.max(np.abs(trial.x_plus - trial_x)) >= np.max(np.abs(residual)):
            break
        x, s = trial_x, trial
    return x, s, float(np.max(np.abs(s.x_plus - x)))


def _subspace(constraints: np.ndarray, n: int) -> np.ndarray:
    """Orthonormal basis (n, k) of {dx : C dx = 0} (as ``ocp.stride.stride_jacobian``)."""
    if len(constraints) == 0:
        return np.eye(n)
    _, sv, vt = np.linalg.svd(np.atleast_2d(constraints))
    return vt[int(np.sum(sv > 1e-12 * sv.max())):].T


def same_cycle(a: Cycle, b: Cycle) -> bool:
    """Same knee sequence and exact initial states within ``SAME_CYCLE_TOL``."""
    return (a.knee_sequence == b.knee_sequence and a.x0.shape == b.x0.shape
            and float(np.max(np.abs(a.x0 - b.x0))) <= SAME_CYCLE_TOL)


def distinct_cycles(cycles: Sequence[Cycle | None]) -> list[Cycle]:
    """One per cycle (an NLP-found one preferred), by increasing period."""
    kept: list[Cycle] = []
    for cycle in sorted((c for c in cycles if c is not None), key=lambda c: c.found_by != "nlp"):
        if not any(same_cycle(cycle, k) for k in kept):
            kept.append(cycle)
    return sorted(kept, key=lambda c: c.period)


def find_all_cycles(request: GaitRequest, options: SolverOptions = SolverOptions(), workers: int = 1,
                    period_windows: Sequence[tuple[float, float]] | None = None) -> list[Cycle]:
    """Every limit cycle found over the period windows (default :func:`windows`; and over
    the knee sequences of ``auto``), distinct, by increasing period. ``workers`` > 1
    solves that many windows at once in fresh processes."""
    _check_limit_cycle(request)
    jobs = [(c, w) for c in candidate_requests(request) for w in (period_windows or windows(c))]
    if workers <= 1:
        return distinct_cycles([window_cycle(c, w, options) for c, w in jobs])
    context = multiprocessing.get_context("spawn")  # no forked casadi state
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context) as pool:
        return distinct_cycles(list(pool.map(window_cycle, *zip(*jobs), [options] * len(jobs))))


def find_limit_cycle(request: GaitRequest, options: SolverOptions = SolverOptions(),
                     workers: int = 1) -> Gait:
    """The limit cycle of ``request``'s fixed controls as a gait: the plain search from the
    model-scaled guess, standing rejected; if that fails, the most stable cycle that
    :func:`find_all_cycles` found by the NLP (or, when there is none, the failed gait)."""
    _check_limit_cycle(request)
    gait = reject_standing(find_gait(request, options=options, workers=workers))
    if gait.status == "solved":
        return gait
    found = [c for c in find_all_cycles(request, options, workers) if c.gait is not None]
    return min(found, key=lambda c: float(np.max(np.abs(c.multipliers)))).gait if found else gait


def cycle_line(cycle: Cycle) -> str:
    """One line per cycle for ``--all-cycles``: period, step length, speed, x0, stability."""
    verdict = "stable" if cycle.stable else "unstable"
    knee = f"knee sequence {cycle.knee_sequence}, " if cycle.x0.size > 4 else ""
    return (f"{knee}period {cycle.period:.5g} s, step length {cycle.step_length:.5g} m, speed "
            f"{cycle.speed:.5g} m/s, x0 = [{', '.join(f'{v:.5g}' for v in cycle.x0)}], {verdict} "
            f"(|Floquet multipliers| {', '.join(f'{m:.3g}' for m in np.abs(cycle.multipliers))}; "
            f"found by {cycle.found_by}, residual {cycle.residual:.1e})")


def _check_limit_cycle(request: GaitRequest) -> None:
    if not request.limit_cycle:
        raise ValueError("a limit-cycle search leaves speed and step length free (no targets)")
