"""How the step NLP of one concrete gait request is solved: a warm start from a
neighbour's iterate (tables), continuation of targets and slope from there, or a cold
start from the walker's heuristic guess (coarse grid and level ground first where the
walker asks for it).

Speed: the step NLP of one structure (walker and parameters, knee sequence, method,
intervals) is built once per process with the slope and targets as NLP parameters
(``ocp.hybrid.StepProblem.slope_parameter``), its exact derivatives once on the scalar
graph (``ocp.nlp_derivatives``), shared by one solver per IPOPT option set: every slope,
target, guess and continuation step reuses them (a solver per slope cost 5-10 s).
The returned solution's ``attempts`` lists every IPOPT solve the search made.

Exactness: after a converged solve the transcription's own first state is re-simulated
(one adaptive step); while its error exceeds ``REFINE_ABOVE`` the intervals are multiplied
by ``REFINE_FACTOR`` (at most ``MAX_REFINEMENTS`` times) and the NLP re-solved from the
interpolated solution: mesh refinement driven by the re-simulation error estimate. The
returned request records the intervals used.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from types import MappingProxyType

import numpy as np

from ocp.hybrid import StepProblem, build_step_nlp, step_layout
from ocp.resample import resample_guess
from ocp.nlp_derivatives import exact_derivatives
from ocp.capped_solver import CappedSolver
from ocp.solve import NLP, Solution, SolverOptions
from ocp.stride import NoHeelStrike, stride
from problems.gaits.judge import TRANSCRIPTION_TOL
from problems.gaits.request import GaitRequest, targets
from problems.gaits.step import initial_guess, step_problem

REFINE_ABOVE = TRANSCRIPTION_TOL
"""Re-simulation error of the transcription's x0 above which the mesh is refined: the
judge's own gate, so a first solve that passes the judge is not refined (it was refined
from half the gate on, a solve of 1.5 times the intervals for a gait already solved)."""
REFINE_FACTOR = 1.5
MAX_REFINEMENTS = 2
MATCHED_LEVELS = MAX_REFINEMENTS + 1
"""Refinement levels a stored warm iterate may come from (``_matching_guess``): one more than
a search refines, since the table's ladder stage may store optima one level finer
(``table_ladder --refinements 3``: 183 intervals on the KW table's 54)."""
COARSE_METHOD = "hermite-simpson"
"""Method of the coarse grid a cold Kneed Walker search starts on."""
COARSE_FINE_INTERVALS = 90
"""Hermite-Simpson intervals a cold search with another method starts from."""
SOLVER_CACHE_SIZE = 24
"""Solvers kept per process (each a few MB; a KW table uses about 10)."""
SLOPE_STEP_DEG = 1.1
"""Largest slope change (deg) of one continuation step."""

COLD_CONTINUATION_MAX_ITER = 150
"""Iteration cap of each slope-continuation step of a cold search: from the solved gait
1.1 deg away a step converges in 12-60 iterations; one that needs more is heading for
infeasibility through IPOPT's restoration phase, at four times the cost per iteration
(strike-release at 4.3 deg: fails after 150 instead of 303 iterations, 26 s instead of 47)."""

WARM_MAX_ITER = 300
"""Iteration cap of a warm solve (neighbour's optimum, continuation step, refinement): the
KW table's, within which its 55 solved warm-started points converged (at most 290, median
70); the single-gait CLI's default of 1000 let a failing candidate run for minutes."""

MAX_RESTORATIONS = 9
"""A solve is stopped at IPOPT's 9th restoration-phase entry (``ocp.restoration``; status
``Restoration_Phases_Exceeded``). On 67 warm solves of KW table points started as a table
starts them (``results/bench/gaits_failures_before.md``) the 14 that converged to gaits
entered it at most 3 times, all converged ones at most 8, those that ran to their 300
iterations without converging 9-21 times; on cold KW searches
(``results/bench/gaits_failures_cold.json``) converged solves 1-3 times, failing ones
14-22 (the table's cold bent-contact fallbacks 9-15, 88 s of a 91-s one after its 9th)."""

FAST_MAX_ITER = 30
"""Iteration cap of the fast first solve of ``search(fast_first=True)`` (unexpanded
derivatives: quick to build, slower per iteration; ``bench.gaits --fast``: a re-solve from
a stored optimum 5 iterations, 2.4-2.5 s instead of 3 and 7.7-8.3 s; from a neighbour's
optimum and multipliers 20-40 iterations, ``bench.gaits_warm``)."""

WARM_OPTIONS = MappingProxyType({"warm_start_init_point": "yes", "mu_init": 1e-5, "warm_start_bound_push": 1e-9,
                                 "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9})


def cached_solver(request: GaitRequest, intervals: int, options: SolverOptions,
                  expand: bool = True) -> tuple[StepProblem, CappedSolver]:
    """The step problem of ``request`` on ``intervals`` (on its own slope) and the solver
    of its slope-parametric NLP, built once per process for equal arguments. The target
    values and the slope are NLP parameters (``nlp_parameters``) and the guesses do not
    enter the NLP, so requests differing only in them share a solver, and solvers
    differing only in ``options`` share the NLP and its derivatives; ``max_wall_time``
    is not part of the solver (``CappedSolver``, pass it to ``solve``). ``expand``: the
    derivatives on the scalar graph (the default) or on the MX graph
    (``ocp.nlp_derivatives``: quick to build, slow to evaluate)."""
    extra = {k: v for k, v in options.extra.items() if k not in ("max_wall_time", DEADLINE)}
    settings = json.dumps({**{f.name: getattr(options, f.name) for f in dataclasses.fields(options)},
                           "extra": extra}, sort_keys=True)
    solver = _build_solver(_structure(request, intervals), settings, expand)
    return step_problem(request, request.build_model(), intervals), solver


def _structure(request: GaitRequest, intervals: int) -> str:
    """The key of ``request``'s NLP on ``intervals``: the request without its targets,
    slope and guesses (NLP parameters or not in the NLP)."""
    fields = {f.name: getattr(request, f.name) for f in dataclasses.fields(request)
              if not f.name.startswith("guess_")}
    fields["speed_kmh"] = None if request.speed_kmh is None else 1.0
    fields["step_length"] = None if request.step_length is None else 1.0
    fields["slope_deg"] = 0.0
    fields["fixed_controls"] = dict(request.fixed_controls)
    fields["params"] = dict(request.params)
    return json.dumps({"request": fields, "intervals": intervals}, sort_keys=True)


def nlp_parameters(request: GaitRequest) -> np.ndarray:
    """The parameters of a cached solver's NLP for ``request``: (speed m/s, step length m,
    slope rad)."""
    return np.array([*targets(request), math.radians(request.slope_deg)])


@functools.lru_cache(maxsize=SOLVER_CACHE_SIZE)
def _build_nlp(structure: str, expand: bool = True) -> tuple[NLP, dict]:
    """The slope-parametric NLP of a request structure (its model on level ground) and its
    exact derivatives (``expand``: on the scalar graph)."""
    spec = json.loads(structure)
    request = GaitRequest(**spec["request"])
    problem = dataclasses.replace(step_problem(request, request.build_model(), spec["intervals"]),
                                  slope_parameter=True)
    nlp = build_step_nlp(problem)
    return nlp, exact_derivatives(nlp, expand)


@functools.lru_cache(maxsize=SOLVER_CACHE_SIZE)
def _build_solver(structure: str, settings: str, expand: bool = True) -> CappedSolver:
    nlp, derivatives = _build_nlp(structure, expand)
    # with the derivatives given, expanding the oracle too only slows the build (R54: 0.1 s
    # instead of 1.6-2.5 s per option set); IPOPT's f and g evaluations stay a few % of a solve
    return CappedSolver(nlp, derivatives, SolverOptions(**json.loads(settings)))


DEADLINE = "deadline"
"""Key in ``SolverOptions.extra`` of the absolute end (``time.perf_counter`` s) of a
search's wall-time budget, set by ``search`` from ``max_wall_time`` (never passed to IPOPT)."""


def with_deadline(options: SolverOptions) -> SolverOptions:
    """``options`` whose ``max_wall_time`` budget is one deadline for every solve of a search
    (options that already carry a deadline are returned as they are: pass the result to
    several searches and they share the one budget)."""
    if "max_wall_time" not in options.extra or DEADLINE in options.extra:
        return options
    deadline = time.perf_counter() + float(options.extra["max_wall_time"])
    return dataclasses.replace(options, extra={**options.extra, DEADLINE: deadline})


def _cap(options: SolverOptions) -> float:
    """The wall-time cap (s) of the next solve: what is left of the search's budget (at
    least 1 ms, so a solve after the deadline stops at once; inf without a budget)."""
    if DEADLINE in options.extra:
        return max(1e-3, options.extra[DEADLINE] - time.perf_counter())
    return float(options.extra.get("max_wall_time", math.inf))


def _spent(options: SolverOptions) -> bool:
    """Whether the search's wall-time budget is used up (never without a budget)."""
    return DEADLINE in options.extra and time.perf_counter() >= options.extra[DEADLINE]


def search(request: GaitRequest, warm: np.ndarray | None = None, warm_request: GaitRequest | None = None,
           options: SolverOptions = SolverOptions(), cold_fallback: bool = True,
           refinements: int = MAX_REFINEMENTS, warm_duals: tuple[np.ndarray, np.ndarray] | None = None,
           fast_first: bool = False) -> tuple[GaitRequest, object, StepProblem, Solution]:
    """Solve the NLP of one concrete request; returns (request as solved, i.e. with the
    intervals the mesh refinement ended on, model, step problem, solution). At most
    ``refinements`` mesh refinements (0: none).

    ``warm`` is the iterate of a solved gait of the same problem structure (continuation
    in tables) and ``warm_request`` what it solved, ``warm_duals`` its multipliers
    (``Solution.lam_g``, ``Solution.lam_x``; optional: with them a neighbour's warm start
    took 23 and 37 IPOPT iterations instead of 51 and 84 on the KW table, ``bench.gaits_warm``;
    the optimum reached may differ, as from any other start). A ``max_wall_time`` in
    ``options.extra`` is the budget of the whole search, shared by all its solves (warm,
    continuation steps, cold start, refinement); it was each solve's own, so a failing
    warm start with its continuation took several budgets. The NLP of a warm start is
    built before the budget starts. ``fast_first`` (a single
    search from a stored optimum and its multipliers, the CLI at a table point): the warm
    solve is first tried on derivatives of the unexpanded graph, at most ``FAST_MAX_ITER``
    iterations, which skips the 10 s build of the expanded ones when it converges; if the
    direct warm solve fails, the
    targets and slope are moved from there to ``request`` in small steps. Without a warm
    start (or when the warm paths fail and ``cold_fallback``): ``_cold_solve`` from the
    heuristic guess (for a Kneed Walker on the coarse grid, level ground first, continued
    to the slope, then refined to the requested intervals).
    """
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    solution, log = None, []
    matched = None if warm is None else _matching_guess(request, problem, warm)
    duals = warm_duals if matched is not None and warm is not None and matched.shape == warm.shape else None
    if matched is not None:
        # the warm solve's NLP, derivatives and solver are built before the budget starts, so
        # no solve starts with its cap spent on a build (62 failed rows of the committed KW
        # table list a solve of 0 iterations whose solve_s is 0.02-0.7 s: started after
        # their budget was spent; a CI run at 55ea73f had a 26 ms budget spent on the model
        # and step problem before the solver was made)
        _warm_solver(request, problem, options, fast=fast_first and duals is not None)
    options = with_deadline(options)
    if matched is not None and fast_first and duals is not None:
        solution = _note(log, "warm (fast)", request, _warm_solve(request, model, problem, matched, options, duals,
                                                                   fast=True))
    if matched is not None and (solution is None or not solution.success):
        solution = _note(log, "warm", request, _warm_solve(request, model, problem, matched, options, duals))
        if not solution.success and warm_request is not None and not _same_point(warm_request, request) \
                and not _spent(options):
            solution = _continue(warm_request, request, matched, options, duals, log)
    if solution is None or (not solution.success and cold_fallback and not _spent(options)):
        # (a cold start after the deadline would only build its coarse NLP, ~17 s, for a
        # solve stopped at once: bench.gaits_failures, 5 km/h 0.5 m -4.3 deg bent-contact)
        solution = _cold_solve(request, model, problem, options, log)
    found = refine(request, model, problem, solution, options, refinements, log)
    return (*found[:3], dataclasses.replace(found[3], attempts=tuple(log)))


def _note(log: list[str], path: str, request: GaitRequest, solution: Solution) -> Solution:
    """``solution``, noted in ``log`` (``Solution.attempts``; km/h, m, deg, s)."""
    where = ", ".join(f"{v:g} {u}" for v, u in ((request.speed_kmh, "km/h"), (request.step_length, "m"),
                                                (request.slope_deg, "deg")) if v is not None)
    log.append(f"{path} at ({where}) on {request.intervals}: IPOPT {solution.status}, {solution.iterations} "
               f"iterations, {solution.wall_time:.1f} s")
    return solution


def _matching_guess(request: GaitRequest, problem: StepProblem, warm: np.ndarray) -> np.ndarray | None:
    """``warm`` as a guess for ``problem``: as it is when the sizes match, else resampled
    from the refined mesh it came from, at most ``MATCHED_LEVELS`` refinements above
    ``request.intervals`` (None if it fits no level)."""
    size = step_layout(problem).size
    if warm.shape == (size,):
        return warm
    intervals = request.intervals
    for _ in range(MATCHED_LEVELS):
        intervals = _refined(intervals)
        source = step_problem(dataclasses.replace(request, nodes=intervals), problem.model, intervals)
        layout = step_layout(source)
        if warm.shape == (layout.size,):
            return step_layout(problem).pack(resample_guess(source, layout.unpack(warm), problem))
    return None


def _refined(intervals: int) -> int:
    return int(math.ceil(REFINE_FACTOR * intervals))


def transcription_error(model, solution: Solution) -> float:
    """max |S(x_ocp) - x_ocp| of the transcription's first state (inf if no heel strike)."""
    values = solution.values
    x_ocp = np.asarray(values["X0"])[0]
    period = float(np.asarray(values["duration"]).squeeze())
    try:
        step = stride(model, x_ocp, np.asarray(values["P"]).ravel(), t_max=3 * period + 1.0)
    except (NoHeelStrike, RuntimeError):
        return math.inf
    return float(np.max(np.abs(step.x_plus - x_ocp)))


def refine(request, model, problem, solution, options, refinements, log: list[str] | None = None):
    """Mesh refinement (at most ``refinements`` times) while the converged transcription
    re-simulates worse than ``REFINE_ABOVE``; keeps the last converged level (``log``:
    each solve noted, ``_note``)."""
    for _ in range(refinements):
        if not solution.success or transcription_error(model, solution) <= REFINE_ABOVE:
            break
        finer = dataclasses.replace(request, nodes=_refined(problem.intervals))
        # the interpolated optimum is a warm start (a cold barrier start took 169 iterations)
        warm_options = dataclasses.replace(options, max_iter=min(options.max_iter, WARM_MAX_ITER),
                                           extra={**WARM_OPTIONS, **options.extra})
        finer_problem, solver = cached_solver(finer, finer.intervals, warm_options)
        guess = solver.nlp.layout.pack(resample_guess(problem, solution.values, finer_problem))
        trial = solver.solve(guess, nlp_parameters(finer), _cap(options), max_restorations=MAX_RESTORATIONS)
        _note([] if log is None else log, "refinement", finer, trial)
        if not trial.success:
            break
        request, problem, solution = finer, finer_problem, trial
    return request, model, problem, solution


def _warm_solve(request, model, problem, warm, options, duals=None, fast: bool = False) -> Solution:
    """One warm solve (``fast``: on the unexpanded derivatives, at most ``FAST_MAX_ITER`` iterations)."""
    solver = _warm_solver(request, problem, options, fast)
    return solver.solve(warm, nlp_parameters(request), _cap(options), duals, max_restorations=MAX_RESTORATIONS)


def _warm_solver(request: GaitRequest, problem: StepProblem, options: SolverOptions, fast: bool) -> CappedSolver:
    """The cached solver of ``request``'s warm solves (``fast``: on the unexpanded
    derivatives, at most ``FAST_MAX_ITER`` iterations), built on first use."""
    cap = FAST_MAX_ITER if fast else WARM_MAX_ITER
    warm_options = dataclasses.replace(options, max_iter=min(options.max_iter, cap),
                                       extra={**WARM_OPTIONS, **options.extra})
    return cached_solver(request, problem.intervals, warm_options, expand=not fast)[1]


def _continue(start: GaitRequest, goal: GaitRequest, warm: np.ndarray, options, duals=None, log=None) -> Solution:
    """Warm solves along a straight path from ``start``'s targets and slope to ``goal``'s,
    each from the previous step's optimum and multipliers."""
    steps = max(2, int(math.ceil(abs(goal.slope_deg - start.slope_deg) / SLOPE_STEP_DEG)))
    solution = None
    for k in range(1, steps + 1):
        f = k / steps
        between = dataclasses.replace(
            goal, slope_deg=start.slope_deg + f * (goal.slope_deg - start.slope_deg),
            speed_kmh=_lerp(start.speed_kmh, goal.speed_kmh, f),
            step_length=_lerp(start.step_length, goal.step_length, f))
        model = between.build_model()
        solution = _note([] if log is None else log, f"continuation {k}/{steps}", between,
                         _warm_solve(between, model, step_problem(between, model, between.intervals), warm, options,
                                     duals))
        if not solution.success:
            return solution
        warm, duals = solution.w, (solution.lam_g, solution.lam_x)
    return solution


def _same_point(a: GaitRequest, b: GaitRequest) -> bool:
    """Whether ``a`` and ``b`` have the same targets and slope: a continuation from one to
    the other would only repeat the direct warm solve that just failed, from the same
    iterate and multipliers (``bench.gaits_failures``: the table's restart from an earlier
    table's optimum at the same point did so on every failed point)."""
    return (a.speed_kmh, a.step_length, a.slope_deg) == (b.speed_kmh, b.step_length, b.slope_deg)


def _lerp(a: float | None, b: float | None, f: float) -> float | None:
    return None if a is None or b is None else a + f * (b - a)


def _cold_solve(request, model, problem, options, log) -> Solution:
    """Solve from the heuristic guess. A walker with ``coarse_intervals`` (the Kneed
    Walker) is solved on the coarse grid first (another method than ``COARSE_METHOD``
    starts from that method's gait on ``COARSE_FINE_INTERVALS``: from the heuristic guess,
    or from Hermite-Simpson's on 40 intervals, a Radau-5 NLP of 36 intervals ran past 200 s
    on level ground, 5 km/h, 0.7 m, strike-release; from Hermite-Simpson's on 90 it
    converges in 96 iterations) (with ``cold_from_level``: on level ground,
    then continued to the slope there, where each solve is cheap) and refined once to the
    requested intervals. (Starting the refinement with a small barrier
    parameter saves iterations but can land in a worse local optimum: on level ground the
    strike-release gait then costs 0.0646 instead of 0.0636.)"""
    coarse_intervals = request.walker.coarse_intervals
    coarse_request = None
    if coarse_intervals is not None and request.method != COARSE_METHOD:
        # another method starts from the Hermite-Simpson gait on COARSE_FINE_INTERVALS
        coarse_request = dataclasses.replace(request, nodes=COARSE_FINE_INTERVALS, method=COARSE_METHOD)
    elif coarse_intervals is not None and problem.intervals > coarse_intervals:
        coarse_request = dataclasses.replace(request, nodes=coarse_intervals)
    if coarse_request is not None:
        coarse_model = coarse_request.build_model()
        coarse = step_problem(coarse_request, coarse_model, coarse_request.nodes)
        first = _cold_solve(coarse_request, coarse_model, coarse, options, log)
        if not first.success:
            return first
        _, solver = cached_solver(request, problem.intervals, options)
        return _note(log, "cold, from the coarse grid", request, solver.solve(
            solver.nlp.layout.pack(resample_guess(coarse, first.values, problem)), nlp_parameters(request),
            _cap(options), max_restorations=MAX_RESTORATIONS))
    if request.walker.cold_from_level and request.slope_deg != 0.0:
        level = dataclasses.replace(request, slope_deg=0.0)
        level_model = level.build_model()
        first = _cold_solve(level, level_model, step_problem(level, level_model, level.intervals), options, log)
        stepping = dataclasses.replace(options, max_iter=min(options.max_iter, COLD_CONTINUATION_MAX_ITER))
        return _continue(level, request, first.w, stepping, (first.lam_g, first.lam_x), log) if first.success else first
    _, solver = cached_solver(request, problem.intervals, options)
    return _note(log, "cold", request, solver.solve(
        solver.nlp.layout.pack(initial_guess(request, model, problem)), nlp_parameters(request), _cap(options),
        max_restorations=MAX_RESTORATIONS))
