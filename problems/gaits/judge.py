"""The judge of a searched gait: re-simulate, refine onto the exact hybrid orbit, decide.

Every gait is re-simulated from its initial state with the adaptive integrator and event
location (impacts and knee limits included); it is reported as solved only if the
transcription's own first state returns to itself within ``RESIM_TOL`` in every
component (so the reported cost and controls are those of the optimum whose trajectory
is the exact orbit), the refined orbit does too, and its speed and step length are within
``TARGET_RTOL`` of the targets. Stability comes from the Floquet multipliers of the
re-simulated stride map, whose Jacobian comes from the integrator's sensitivities
(``ocp.stride.stride_jacobian``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ocp.hybrid import StepProblem
from ocp.solve import Solution
from ocp.stride import NoHeelStrike, floquet_multipliers, held_limit_rows, polish_fixed_point, stride
from problems.gaits.request import KMH, GaitRequest
from problems.gaits.step import stacked_times, step_problem

RESIM_TOL = 1e-4
"""Largest |x(T+) - x0| (any component; rad, rad/s) of a solved gait's re-simulated step."""
TARGET_RTOL = 1e-3
"""Relative tolerance on the re-simulated speed and step length."""
TRANSCRIPTION_TOL = RESIM_TOL
"""Largest |S(x_ocp) - x_ocp| of the transcription's own first state x_ocp (issue 16
item 1: the transcription itself re-simulates, not only a nearby orbit found afterwards);
it also bounds how far the refinement may move x0."""
RESIM_STEPS_PER_PERIOD = 200
"""Integrator steps per period of the simulations that used to cap the step so as not to
step over a brief knee-limit touch (``problems.gaits.limit_cycles.horizon`` still does);
the judge no longer needs it since ``ocp.simulate`` stops at the event functions' minima."""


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
        # the step problem holds the model's closures; it is rebuilt from the request and
        # the phases (a touch retry's differ from the request's, ``problems.gaits.touch``)
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "problem"}
        return (_gait_with_problem, (fields, self.problem.phases, self.problem.slope_parameter))


def _gait_with_problem(fields: dict, phases=None, slope_parameter: bool = False) -> Gait:
    request = fields["request"]
    problem = step_problem(request, request.build_model(), request.intervals)
    if phases is not None and (phases != problem.phases or slope_parameter):
        problem = dataclasses.replace(problem, phases=phases, slope_parameter=slope_parameter)
    return Gait(problem=problem, **fields)


_AT_CONTACT = "heel strike at t = 0 s: the first state is already at contact, swing foot ahead and moving down"
"""Why a stride of zero period is no re-simulation: the simulator takes the heel strike of a
first state that is a pre-impact one at once (in session 9 such an unconverged iterate,
KW 5 km/h 0.6 m +4.3 deg, crashed the table's search: ZeroDivisionError at the speed)."""


def judge(request: GaitRequest, model, problem: StepProblem, solution: Solution) -> Gait:
    """Re-simulate the solution and decide whether it is a gait.

    The transcription's initial state is refined to a fixed point of the exact hybrid
    stride map (adaptive integration, events located) with the optimised controls; the
    gait is the refined one. It is solved when the NLP converged, the transcription's own
    x0 re-simulates within ``TRANSCRIPTION_TOL`` (and so the refinement moved it by no
    more), re-simulation from the reported x0 returns to it within ``RESIM_TOL``, and the
    re-simulated speed and step length meet the targets within ``TARGET_RTOL``. A gait
    already failed by the first two (IPOPT not converged, or the transcription's x0 off
    its own stride) is not refined: its re-simulation is that stride from the
    transcription's x0, and it has no Floquet multipliers.
    """
    values = solution.values
    controls = dict(zip(model.control_names, np.asarray(values["P"]).ravel()))
    x_ocp = np.asarray(values["X0"])[0]
    period = float(np.asarray(values["duration"]).squeeze())
    step_length = float(np.asarray(values["step_length"]).squeeze())
    p = np.asarray(values["P"]).ravel()
    nan = float("nan")
    x0, resim, polished = x_ocp, None, False
    resim_error = transcription_error = resim_speed = resim_length = nan
    floquet = np.zeros(0, dtype=complex)
    reasons = [] if solution.success else [f"NLP not solved ({solution.status})"]
    # no cap on the integrator's step: ocp.simulate finds brief limit touches and scuffs
    # at the event functions' local minima (a cap of period / RESIM_STEPS_PER_PERIOD did
    # not always, and made the judge 2-5 times slower)
    horizon = dict(t_max=3 * period + 1.0)
    try:
        first = stride(model, x_ocp, p, **horizon)
        if not first.period > 0.0:
            raise RuntimeError(_AT_CONTACT)
        transcription_error = float(np.max(np.abs(first.x_plus - x_ocp)))
        if solution.success and transcription_error <= TRANSCRIPTION_TOL:
            # resim: the stride from the returned x0 (polish keeps the stride of its best state)
            x0, resim, jacobian, _ = polish_fixed_point(model, x_ocp, p, held_limit_rows(model, x_ocp),
                                                        first=first, **horizon)
            floquet, polished = floquet_multipliers(jacobian), True
            if not resim.period > 0.0:   # the polish ended on a state at contact (frozen-code KW 5/0.6/+4.3, session 10)
                resim, floquet = None, np.zeros(0, dtype=complex)
                raise RuntimeError("polished to a first state already at contact (heel strike at t = 0 s)")
        else:
            # failed whatever a polish finds (its sensitivity run and chord-Newton strides were
            # 80-91 % of a failed point's judging, bench.gaits_failures): the evidence is the stride itself
            resim = first
        resim_error = float(np.max(np.abs(resim.x_plus - x0)))
        resim_length = resim.step_length
        resim_speed = resim.step_length / resim.period
    except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
        reasons.append(f"re-simulation failed ({exc})")
    if resim is not None:  # else 're-simulation failed (...)' already says why
        if not transcription_error <= TRANSCRIPTION_TOL:
            reasons.append(f"transcription re-simulates with error {transcription_error:.2e} > {TRANSCRIPTION_TOL:.0e}")
        elif not np.max(np.abs(x0 - x_ocp)) <= TRANSCRIPTION_TOL:
            reasons.append(f"exact orbit is {np.max(np.abs(x0 - x_ocp)):.3g} from the transcription")
        if not resim_error <= RESIM_TOL and polished:  # else the transcription's error says it
            reasons.append(f"re-simulation error {resim_error:.2e} > {RESIM_TOL:.0e}")
        checks = []
        if request.speed_kmh is not None:
            checks.append(("speed (km/h)", resim_speed / KMH, request.speed_kmh))
        if request.step_length is not None:
            checks.append(("step length (m)", resim_length, request.step_length))
        for name, got, want in checks:
            if not abs(got - want) <= TARGET_RTOL * want:
                reasons.append(f"re-simulated {name} {got:.6g} misses target {want:.6g}")
    if reasons:
        binding = _controls_at_bounds(request, controls, problem)
        if binding:
            reasons.append(f"controls at their bounds: {binding}")
    status = "failed" if reasons else "solved"
    return Gait(request, status, "; ".join(reasons), solution, problem, controls, x0, period,
                step_length / period if period > 0.0 else nan, step_length, resim_error, transcription_error, resim_speed,
                resim_length, floquet, resim)


def _controls_at_bounds(request: GaitRequest, controls: dict[str, float], problem: StepProblem) -> str:
    """The free controls on (within 1e-6 relative of) a bound, as 'name=value (lower|upper)':
    evidence of the limit that binds where no gait is found."""
    found = []
    for name, value in controls.items():
        lo, hi = problem.control_bounds[name]
        if name in request.fixed_controls or lo == hi:
            continue
        for side, bound in (("lower", lo), ("upper", hi)):
            if abs(value - bound) <= 1e-6 * max(1.0, abs(bound)):
                found.append(f"{name}={value:.4g} ({side})")
    return ", ".join(found)


def best_gait(gaits: Sequence[Gait], first_solved_wins: bool = False) -> Gait:
    """The cheapest solved gait (``first_solved_wins``: the first solved one, the gaits
    being in order of preference, as the knee-sequence setting 'thesis'); if none solved,
    the one closest to re-simulating."""
    solved = [g for g in gaits if g.status == "solved"]
    if solved and first_solved_wins:
        return solved[0]
    if solved:
        return min(solved, key=lambda g: g.solution.cost)
    return min(gaits, key=lambda g: g.resim_error if math.isfinite(g.resim_error) else math.inf)
