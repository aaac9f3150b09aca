"""Cyclic gait searches for both walkers: build, solve, re-simulate, judge.

* Anthropomorphic Walker, thesis (3.14): for a target speed and step length, the periodic
  step and its controls (kappa, iota); a square feasibility problem.
* Kneed Walker, thesis (4.9)-(4.10): the efficient periodic step for a slope, speed and
  step length, minimising a_iota iota^1.5 + sum_j a_j / T int tau_j^2 dt with the thesis
  weights over the initial state and the spring parameters.
* Either model with every control fixed: the limit cycle (speed and step length free).

Every gait is re-simulated from its initial state with the adaptive integrator and event
location (impacts and knee limits included); it is reported as solved only if it returns
to its initial state within ``RESIM_TOL`` in every component and its speed and step
length are within ``TARGET_RTOL`` of the targets. Stability comes from the Floquet
multipliers of the re-simulated stride map.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import brentq

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedParams, KneedWalker
from dynamics.walkers.params import with_overrides
from ocp.hybrid import Phase, StepProblem, build_step_nlp, resample_guess
from ocp.solve import Solution, Solver, SolverOptions
from ocp.stride import NoHeelStrike, floquet_multipliers, held_limit_rows, polish_fixed_point, stride
from ocp.transcription import method_from_name

RESIM_TOL = 1e-4
TARGET_RTOL = 1e-3
TRANSCRIPTION_TOL = 1e-2
RESIM_STEPS_PER_PERIOD = 200
SLOPE_STEP_DEG = 1.1
KMH = 1 / 3.6
MODELS = ("anthropomorphic", "kneed")

# kappa may be negative: slow, long steps need a hip torque that slows the swing leg
AW_CONTROL_BOUNDS = {"kappa": (-20.0, 50.0), "iota": (0.0, 2.0)}
KW_CONTROL_BOUNDS = {
    "kK1": (0.0, 100.0), "dK1": (0.0, 10.0), "kK2": (0.0, 100.0), "dK2": (0.0, 10.0),
    "phi0K2": (-1.0, 2.0), "kH": (0.0, 100.0), "kTo": (0.0, 200.0), "phi0To": (-1.0, 1.0),
    "dTo": (0.0, 50.0), "iota": (1e-6, 2.0),
}
KW_TORQUE_WEIGHTS = {"stance_knee": 0.3, "hip": 0.007, "swing_knee": 0.007, "torso": 0.034}
KW_IMPULSE_WEIGHT = 0.62
KW_IMPULSE_POWER = 1.5
AW_CONTROL_GUESS = {"kappa": 0.7, "iota": 0.05}
KW_CONTROL_GUESS = {"kK1": 1.0, "dK1": 0.05, "kK2": 0.1, "dK2": 0.05, "phi0K2": 0.0, "kH": 1.0,
                    "kTo": 5.0, "phi0To": 0.0, "dTo": 0.2, "iota": 0.05}

# Knee-limit mode sequences over a Kneed Walker step: per phase (stance knee locked,
# swing knee locked) and the guessed fraction of the step it takes.
KNEE_SEQUENCES: dict[str, tuple[tuple[tuple[bool, bool], float], ...]] = {
    "strike-release": (((True, False), 0.6), ((True, True), 0.25), ((False, True), 0.15)),
    "strike": (((True, False), 0.7), ((True, True), 0.3)),
    "free": (((False, False), 1.0),),
}
# "auto" searches these sequences and keeps the cheapest gait that re-simulates: "free"
# (no limit is ever reached; fast, and the one that solves uphill) first
AUTO = "auto"
AUTO_CANDIDATES = ("free", "strike-release")
COARSE_INTERVALS = 40


@dataclass(frozen=True)
class GaitRequest:
    """What to search for. Speeds in km/h and slopes in degrees as on the command line;
    ``speed_kmh``/``step_length`` None leave them free (limit-cycle search), and then the
    ``guess_*`` values shape the initial guess. ``max_period`` bounds the step (s)."""

    model: str = "kneed"
    slope_deg: float = 0.0
    speed_kmh: float | None = 5.0
    step_length: float | None = 0.7
    fixed_controls: Mapping[str, float] = field(default_factory=dict)
    params: Mapping[str, float] = field(default_factory=dict)
    method: str = "hermite-simpson"
    nodes: int = 0
    knee_sequence: str = AUTO
    guess_speed_kmh: float = 5.0
    guess_step_length: float = 0.7
    max_period: float = 3.0

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"unknown model {self.model!r}; choose from {MODELS}")
        method_from_name(self.method)
        if not math.isfinite(self.slope_deg) or abs(self.slope_deg) >= 45:
            raise ValueError(f"slope must be a finite angle within +-45 degrees, got {self.slope_deg}")
        if self.speed_kmh is not None and not (math.isfinite(self.speed_kmh) and self.speed_kmh > 0):
            raise ValueError(f"speed must be a positive number of km/h, got {self.speed_kmh}")
        if self.step_length is not None and not (math.isfinite(self.step_length) and self.step_length > 0):
            raise ValueError(f"step length must be a positive number of metres, got {self.step_length}")
        if not (self.guess_speed_kmh > 0 and self.guess_step_length > 0 and self.max_period > 0.2):
            raise ValueError("guess speed and step length must be positive and max period > 0.2 s")
        if self.nodes and self.nodes < 2:
            raise ValueError(f"nodes must be >= 2, got {self.nodes}")
        if self.knee_sequence not in KNEE_SEQUENCES and self.knee_sequence != AUTO:
            raise ValueError(f"unknown knee sequence {self.knee_sequence!r}; choose from {sorted(KNEE_SEQUENCES)} or {AUTO!r}")
        for name, value in self.fixed_controls.items():
            if not math.isfinite(value):
                raise ValueError(f"control {name} must be finite, got {value}")
        model = self.build_model()
        unknown = sorted(set(self.fixed_controls) - set(model.control_names))
        if unknown:
            raise ValueError(f"unknown control(s) {unknown} for the {self.model} walker; known: {list(model.control_names)}")
        if self.limit_cycle and len(self.fixed_controls) != len(model.control_names):
            free = [c for c in model.control_names if c not in self.fixed_controls]
            raise ValueError(f"a limit-cycle search (no speed or step-length target) needs every control fixed; free: {free}")

    @property
    def limit_cycle(self) -> bool:
        return self.speed_kmh is None and self.step_length is None

    @property
    def intervals(self) -> int:
        return self.nodes or (80 if self.model == "anthropomorphic" else 90)

    def build_model(self):
        """The walker with the slope and parameter overrides (raises on unknown names)."""
        slope = math.radians(self.slope_deg)
        if self.model == "anthropomorphic":
            return AnthropomorphicWalker(with_overrides(AnthropomorphicParams(slope=slope), self.params))
        return KneedWalker(with_overrides(KneedParams(slope=slope), self.params))


@dataclass(frozen=True)
class Gait:
    """A searched gait with its verdict. ``status`` is 'solved' only when the NLP converged
    and the re-simulation reproduced it; ``reason`` says why not otherwise."""

    request: GaitRequest
    status: str
    reason: str
    solution: Solution
    problem: StepProblem
    controls: dict[str, float]
    x0: np.ndarray
    period: float
    speed: float
    step_length: float
    resim_error: float
    transcription_error: float
    resim_speed: float
    resim_step_length: float
    floquet: np.ndarray
    resim: object | None

    @property
    def stable(self) -> bool:
        return bool(self.floquet.size) and bool(np.max(np.abs(self.floquet)) < 1.0)

    @property
    def times(self) -> np.ndarray:
        """Times (s) of the solution's points, phases concatenated."""
        return stacked_times(self.problem, self.solution)

    @property
    def states(self) -> np.ndarray:
        return np.vstack([self.solution.values[f"X{i}"] for i in range(len(self.problem.phases))])

    @property
    def torques(self) -> np.ndarray:
        return np.vstack([self.solution.values[f"torques{i}"] for i in range(len(self.problem.phases))])

    def __reduce__(self):
        # the step problem holds the model's closures; it is rebuilt from the request
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "problem"}
        return (_gait_with_problem, (fields,))


def _gait_with_problem(fields: dict) -> Gait:
    request = fields["request"]
    return Gait(problem=step_problem(request, request.build_model(), request.intervals), **fields)


def stacked_times(problem: StepProblem, solution: Solution) -> np.ndarray:
    times, start = [], 0.0
    for i, phase in enumerate(problem.phases):
        duration = float(np.asarray(solution.values[f"T{i}"]).squeeze())
        times.append(start + duration * problem.method.point_times(phase.intervals))
        start += duration
    return np.concatenate(times)


def step_problem(request: GaitRequest, model, intervals: int) -> StepProblem:
    """The transcribed problem for ``request`` with ``intervals`` in total."""
    bounds = dict(AW_CONTROL_BOUNDS if request.model == "anthropomorphic" else KW_CONTROL_BOUNDS)
    for name, value in request.fixed_controls.items():
        bounds[name] = (value, value)
    common = dict(
        model=model, method=method_from_name(request.method), control_bounds=bounds,
        duration_bounds=(0.2, request.max_period),
        target_speed=request.speed_kmh is not None, target_step_length=request.step_length is not None,
    )
    if request.model == "anthropomorphic":
        return StepProblem(phases=(Phase((), intervals),), clearance="when_armed", **common)
    phases = _split_phases(KNEE_SEQUENCES[request.knee_sequence], intervals)
    weights = {} if request.limit_cycle else KW_TORQUE_WEIGHTS
    impulse = 0.0 if request.limit_cycle else KW_IMPULSE_WEIGHT
    return StepProblem(phases=phases, torque_weights=weights, impulse_weight=impulse,
                       impulse_power=KW_IMPULSE_POWER, **common)


def _split_phases(sequence, intervals: int) -> tuple[Phase, ...]:
    counts = [max(2, int(round(fraction * intervals))) for _, fraction in sequence]
    counts[0] += intervals - sum(counts)
    if counts[0] < 2:
        raise ValueError(f"{intervals} intervals are too few for {len(sequence)} phases")
    return tuple(Phase(locked, n) for (locked, _), n in zip(sequence, counts))


def targets(request: GaitRequest) -> tuple[float, float]:
    """(speed m/s, step length m) for the NLP parameters; guesses when free."""
    speed = (request.speed_kmh if request.speed_kmh is not None else request.guess_speed_kmh) * KMH
    return speed, request.step_length if request.step_length is not None else request.guess_step_length


def initial_guess(request: GaitRequest, model, problem: StepProblem) -> dict[str, np.ndarray]:
    """A symmetric, human-like guess: legs scissor through the step at constant rate."""
    speed, length = targets(request)
    duration = length / speed
    control_guess = AW_CONTROL_GUESS if request.model == "anthropomorphic" else KW_CONTROL_GUESS
    controls = {**control_guess, **request.fixed_controls}
    guess = {"P": [[controls[c] for c in model.control_names]]}
    if request.model == "anthropomorphic":
        prm = model.params
        R, L = prm.foot_radius, prm.leg_length
        phi = brentq(lambda f: -2 * (R * f + (L - R) * np.sin(f)) - length, -1.5, 0.0)
        s = problem.method.point_times(problem.phases[0].intervals)
        X = np.zeros((len(s), 4))
        X[:, 0], X[:, 1] = -phi + 2 * phi * s, phi - 2 * phi * s
        X[:, 2], X[:, 3] = 2 * phi / duration, -2 * phi / duration
        guess.update(X0=X, A0=np.zeros((len(s), 2)), T0=[[duration]])
        return guess
    alpha = np.arcsin(min(0.9, length / (2 * model.params.leg_length)))
    sequence = KNEE_SEQUENCES[request.knee_sequence]
    start = 0.0
    for i, (phase, (_, fraction)) in enumerate(zip(problem.phases, sequence)):
        s = start + fraction * problem.method.point_times(phase.intervals)
        start += fraction
        X = np.zeros((len(s), 10))
        X[:, 0] = -model.params.slope / 3
        X[:, 1] = alpha - 2 * alpha * s
        X[:, 2] = X[:, 1] - (0.0 if phase.locked[0] else 0.1 * np.sin(np.pi * s))
        X[:, 3] = -alpha + 2 * alpha * s
        X[:, 4] = X[:, 3] - (0.0 if phase.locked[1] else 0.6 * np.sin(np.pi * np.minimum(s / 0.7, 1.0)))
        X[:, 6:8] = -2 * alpha / duration
        X[:, 8:10] = 2 * alpha / duration
        W = np.zeros((len(s), 2))
        W[:, 0], W[:, 1] = 0.5 * phase.locked[0], 0.1 * phase.locked[1]
        guess.update({f"X{i}": X, f"A{i}": np.zeros((len(s), 5)), f"W{i}": W, f"T{i}": [[fraction * duration]]})
    return guess


COLD_CONTINUATION_MAX_ITER = 150
"""Iteration cap of each slope-continuation step of a cold search: from the solved gait
1.1 deg away a step converges in 12-60 iterations; one that needs more is heading for
infeasibility through IPOPT's restoration phase, at four times the cost per iteration
(strike-release at 4.3 deg: fails after 150 instead of 303 iterations, 26 s instead of 47)."""

WARM_OPTIONS = {"warm_start_init_point": "yes", "mu_init": 1e-5, "warm_start_bound_push": 1e-9,
                "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9}


def find_gait(request: GaitRequest, warm: np.ndarray | None = None, warm_request: GaitRequest | None = None,
              options: SolverOptions = SolverOptions(), cold_fallback: bool = True, workers: int = 1) -> Gait:
    """Search, verify and judge one gait (``search`` then ``judge``); with
    ``knee_sequence='auto'`` every candidate sequence (in up to ``workers`` processes),
    keeping the best (``best_gait``)."""
    candidates = candidate_requests(request)
    if len(candidates) > 1:
        return best_gait(find_candidates(candidates, options, cold_fallback, workers))
    return judge(request, *search(request, warm, warm_request, options, cold_fallback))


def find_candidates(candidates: Sequence[GaitRequest], options: SolverOptions = SolverOptions(),
                    cold_fallback: bool = True, workers: int = 1,
                    on_done: Callable[[Gait], None] | None = None) -> list[Gait]:
    """``find_gait`` of each concrete request, in candidate order; with ``workers`` > 1 in
    that many fresh processes at once (each search is single-threaded, so on two cores the
    two knee sequences of ``auto`` take as long as the slower one). ``on_done`` is called
    with each gait as it finishes."""
    if workers <= 1 or len(candidates) == 1:
        gaits = []
        for candidate in candidates:
            gaits.append(find_gait(candidate, options=options, cold_fallback=cold_fallback))
            if on_done is not None:
                on_done(gaits[-1])
        return gaits
    gaits: list[Gait | None] = [None] * len(candidates)
    context = multiprocessing.get_context("spawn")  # no forked casadi state
    with ProcessPoolExecutor(max_workers=min(workers, len(candidates)), mp_context=context) as pool:
        futures = {pool.submit(find_gait, c, options=options, cold_fallback=cold_fallback): k
                   for k, c in enumerate(candidates)}
        for future in as_completed(futures):
            gaits[futures[future]] = future.result()
            if on_done is not None:
                on_done(gaits[futures[future]])
    return gaits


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


def candidate_requests(request: GaitRequest) -> tuple[GaitRequest, ...]:
    """The concrete searches behind ``request``: one per knee sequence for a Kneed Walker
    with ``knee_sequence='auto'``, else ``request`` itself."""
    if request.model != "kneed" or request.knee_sequence != AUTO:
        return (request,)
    return tuple(dataclasses.replace(request, knee_sequence=s) for s in AUTO_CANDIDATES)


def best_gait(gaits: Sequence[Gait]) -> Gait:
    """The cheapest solved gait; if none solved, the one closest to re-simulating."""
    solved = [g for g in gaits if g.status == "solved"]
    if solved:
        return min(solved, key=lambda g: g.solution.cost)
    return min(gaits, key=lambda g: g.resim_error if math.isfinite(g.resim_error) else math.inf)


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
    """Solve from the heuristic guess. A Kneed Walker is solved on the coarse grid first
    (on level ground, then continued to the slope there, where each solve is cheap) and
    refined once to the requested intervals. (Starting the refinement with a small barrier
    parameter saves iterations but can land in a worse local optimum: on level ground the
    strike-release gait then costs 0.0646 instead of 0.0636.)"""
    if request.model == "kneed" and problem.intervals > COARSE_INTERVALS:
        coarse_request = dataclasses.replace(request, nodes=COARSE_INTERVALS)
        coarse_model = coarse_request.build_model()
        coarse = step_problem(coarse_request, coarse_model, COARSE_INTERVALS)
        first = _cold_solve(coarse_request, coarse_model, coarse, options)
        if not first.success:
            return first
        nlp = build_step_nlp(problem)
        return Solver(nlp, options).solve(nlp.layout.pack(resample_guess(coarse, first.values, problem)),
                                          np.array(targets(request)))
    if request.model == "kneed" and request.slope_deg != 0.0:
        level = dataclasses.replace(request, slope_deg=0.0)
        level_model = level.build_model()
        first = _cold_solve(level, level_model, step_problem(level, level_model, level.intervals), options)
        stepping = dataclasses.replace(options, max_iter=min(options.max_iter, COLD_CONTINUATION_MAX_ITER))
        return _continue(level, request, first.w, stepping) if first.success else first
    nlp = build_step_nlp(problem)
    return Solver(nlp, options).solve(nlp.layout.pack(initial_guess(request, model, problem)),
                                      np.array(targets(request)))


def judge(request: GaitRequest, model, problem: StepProblem, solution: Solution) -> Gait:
    """Re-simulate the solution and decide whether it is a gait.

    The transcription's initial state is refined to a fixed point of the exact hybrid
    stride map (adaptive integration, events located) with the optimised controls; the
    gait is the refined one. It is solved when the NLP converged, the refinement moved the
    state by at most ``TRANSCRIPTION_TOL`` (the transcription was close to a true orbit
    with the same events), re-simulation from the reported x0 returns to it within
    ``RESIM_TOL``, and the re-simulated speed and step length meet the targets within
    ``TARGET_RTOL``.
    """
    values = solution.values
    controls = dict(zip(model.control_names, np.asarray(values["P"]).ravel()))
    x_ocp = np.asarray(values["X0"])[0]
    period = float(np.asarray(values["duration"]).squeeze())
    step_length = float(np.asarray(values["step_length"]).squeeze())
    p = np.asarray(values["P"]).ravel()
    nan = float("nan")
    x0, resim = x_ocp, None
    resim_error = transcription_error = resim_speed = resim_length = nan
    floquet = np.zeros(0, dtype=complex)
    reasons = [] if solution.success else [f"NLP not solved ({solution.status})"]
    # a capped step keeps the integrator from stepping over a brief grazing touch of a
    # knee limit, which the event functions would otherwise never see change sign
    horizon = dict(t_max=3 * period + 1.0, max_step=period / RESIM_STEPS_PER_PERIOD)
    try:
        transcription_error = float(np.max(np.abs(stride(model, x_ocp, p, **horizon).x_plus - x_ocp)))
        x0, resim, jacobian, _ = polish_fixed_point(model, x_ocp, p, held_limit_rows(model, x_ocp), **horizon)
        floquet = floquet_multipliers(jacobian)
        resim = stride(model, x0, p, **horizon)
        resim_error = float(np.max(np.abs(resim.x_plus - x0)))
        resim_length = resim.step_length
        resim_speed = resim.step_length / resim.period
    except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
        reasons.append(f"re-simulation failed ({exc})")
    if not np.max(np.abs(x0 - x_ocp)) <= TRANSCRIPTION_TOL:
        reasons.append(f"exact orbit is {np.max(np.abs(x0 - x_ocp)):.3g} from the transcription")
    if not resim_error <= RESIM_TOL:
        reasons.append(f"re-simulation error {resim_error:.3g} > {RESIM_TOL:g}")
    checks = []
    if request.speed_kmh is not None:
        checks.append(("speed", resim_speed, request.speed_kmh * KMH))
    if request.step_length is not None:
        checks.append(("step length", resim_length, request.step_length))
    for name, got, want in checks:
        if not abs(got - want) <= TARGET_RTOL * want:
            reasons.append(f"re-simulated {name} {got:.6g} misses target {want:.6g}")
    status = "failed" if reasons else "solved"
    return Gait(request, status, "; ".join(reasons), solution, problem, controls, x0, period,
                step_length / period, step_length, resim_error, transcription_error, resim_speed,
                resim_length, floquet, resim)
