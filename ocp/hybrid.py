"""One step of a hybrid walker as a multi-phase direct-transcription NLP with periodicity.

The step runs from just after a heel strike to just before the next one and is split into
phases with fixed joint-limit modes (``Phase.locked``: which limits are held). This is how
the transcription respects the event-driven physics of thesis §4.1.2 exactly:

  * a limit that is free in a phase satisfies a_j^T u >= b_j at every point and exerts no
    torque; with ``limit_margin`` > 0 and a limit that the sequence locks in another phase,
    a_j^T u >= b_j + limit_margin at every point more than ``LIMIT_MARGIN_EDGE`` intervals
    from a phase end where the limit is reached or released by design and from the heel
    strike. Why: an optimum that wants the limit touches it mid-phase at one
    point with zero slope, and between the points the polynomial (and the exact flow) dips
    through it (by ~ |acceleration| dt^2 / 8), so the exact trajectory takes a knee strike
    there that removes a velocity ~ sqrt(2 |acceleration| dip) and the transcription is a
    fake orbit (KW 5 km/h 0.8 m level: re-simulation error 7.8e-4 at any mesh); a margin
    far above that dip and the transcription error keeps the exact flow off the limit;
  * a limit that is locked is on its boundary with zero velocity and acceleration, held by a
    constraint torque tau_v >= 0 (the limit can only push, (4.7)-(4.8)); with
    ``torque_margin`` > 0, tau_v >= torque_margin away from the phase's ends (a torque
    touching zero mid-phase is a grazing release: ``torque_lower_bounds``);
  * free -> locked between phases is a knee strike: the limit is reached with velocity into
    it and the velocity is removed impulsively by (4.6), exactly as the simulator does;
  * locked -> free is a release: tau_v reaches zero, the state is continuous;
  * a limit ``Phase.touched`` at a phase's start is struck there as by a lock, then free:
    a graze mid-phase made an event the transcription has, as the exact flow has it;
  * with ``swing_strike_ahead`` (an option) the swing knee's strike is a phase boundary
    after the legs pass (swing foot ahead), so no straight-legged passing grazes the ground;
  * the heel strike at the end applies the impact map (toe-off, heel strike, relabelling),
    then stops the velocity into the limits locked in the first phase; limits free in the
    first phase that start on their boundary must leave it (velocity >= 0).

Decision variables per phase: states ``X`` at the method's points, accelerations ``A``
(the equations of motion are imposed implicitly, Mbar uddot = F + A^T tau_v, which keeps
exact Hessians sparse and cheap), limit torques ``W`` and the phase duration. Shared:
the constant controls ``P``. Constraints besides the above: collocation defects, the
heel-strike guard at the end (value 0, armed), periodicity, the optional speed and
step-length targets, and swing-foot clearance at interior points (everywhere, or only
while the guard is armed for models that may scuff mid-swing, like the AW).

Cost (thesis (4.9)): impulse_weight * iota^impulse_power + sum_j w_j / T int tau_j^2 dt
over the model's named joint torques (the limit torques are structural and cost nothing);
zero weights give a pure feasibility problem. Targets (and, with ``slope_parameter``, the
slope) are NLP parameters, so one solver serves a whole sweep.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import casadi as ca
import numpy as np

from ocp.constraint_rows import ConstraintRows
from ocp.layout import Layout
from ocp.slope_gravity import gravity_change
from ocp.solve import NLP
from ocp.transcription import Transcription

ARMED_MARGIN = 1e-3
ARMED_RAMP = 0.01
MIN_PHASE_DURATION = 0.01
LIMIT_MARGIN_EDGE = 2
"""Intervals at a phase end where a free limit is reached or released by design (a knee
strike next, a release before) in which only a_j^T u >= b_j holds, not the margin."""
PARAMETER_NAMES = ("speed", "step_length")
SLOPE_PARAMETER = "slope"
"""Third NLP parameter (rad, positive uphill) of a problem with ``slope_parameter``."""


@dataclass(frozen=True)
class Phase:
    """A part of the step with fixed limit modes; ``locked[j]`` holds limit j. ``touched[j]``
    (default: none): limit j is struck at the phase's start, as by a lock ((4.6): on its
    boundary, the velocity into it removed), but free in the phase: the knee leaves it at
    once, as the simulator's (4.7) decides when the acceleration points away (a graze mid-phase
    the transcription then sees: ``bench.gaits_exact``)."""

    locked: tuple[bool, ...]
    intervals: int
    touched: tuple[bool, ...] = ()

    def __post_init__(self) -> None:
        if self.intervals < 2:
            raise ValueError(f"a phase needs >= 2 intervals, got {self.intervals}")
        if self.touched and (len(self.touched) != len(self.locked) or any(map(all, zip(self.touched, self.locked)))):
            raise ValueError(f"touched {self.touched} needs one mode per limit, none of them locked {self.locked}")

    @property
    def struck(self) -> tuple[bool, ...]:
        """Limits reached at the phase's start by a knee strike: locked or touched there."""
        return tuple(bool(a or b) for a, b in zip(self.locked, self.touched or (False,) * len(self.locked)))


@dataclass(frozen=True)
class StepProblem:
    """Specification of one periodic step (a value; ``build_step_nlp`` makes the NLP).

    ``control_bounds`` gives (lower, upper) for every control; equal bounds fix it.
    ``speed`` (m/s) and ``step_length`` (m) are targets when ``target_speed`` /
    ``target_step_length`` are True; their values are NLP parameters. Without a speed
    target the step must move the origin forward by at least ``min_step_length`` (m):
    with 0 the standing solution (a step of length 0) is feasible.
    """

    model: object
    method: Transcription
    phases: tuple[Phase, ...]
    control_bounds: Mapping[str, tuple[float, float]]
    duration_bounds: tuple[float, float] = (0.2, 3.0)
    target_speed: bool = True
    target_step_length: bool = True
    torque_weights: Mapping[str, float] = field(default_factory=dict)
    impulse_weight: float = 0.0
    impulse_power: float = 1.5
    clearance: str = "everywhere"
    min_step_length: float = 0.0
    limit_margin: float = 0.0
    """Distance (rad) free limits keep from their boundary inside a phase (module docstring)."""
    unlocked_margin: bool = False
    """Also keep ``limit_margin`` from a limit never locked by a sequence that locks another
    (bent-contact's swing knee; ``free`` is left alone): ``limit_lower_bounds``."""
    torque_margin: float = 0.0
    """Least constraint torque tau_v (N m) of a locked limit inside its phase (module docstring)."""
    clearance_margin: float = 0.0
    """Least swing-foot clearance (m) while ahead of the stance foot (full from ``ARMED_RAMP`` m),
    but in the last ``LIMIT_MARGIN_EDGE`` intervals: a graze there is an early heel strike."""
    slope_parameter: bool = False
    """The ground slope (rad) is a third NLP parameter (``ocp.slope_gravity``): the
    model's own slope is then only the reference the gravity change is taken from."""
    swing_strike_ahead: float | None = None
    """With d (m): each strike of the limit named ``swing_knee`` (free -> locked between
    phases) has the swing foot >= d ahead of the stance foot (the guard's armed distance):
    the knee locks after the legs pass, bent as they pass, so the foot clears the ground
    there. strike-release optima lock it before: both legs straight as they pass, the foot
    ON the ground (``bench.gaits_scuff``). None: anywhere."""
    passing_clearance: float = 0.0
    """With ``swing_strike_ahead`` d: least swing-foot clearance (m) where the swing foot is
    within d of the stance foot along the slope (ramped out over ``ARMED_RAMP`` m beyond):
    the knee, free there, bends so the foot clears the ground as the legs pass."""

    def __post_init__(self) -> None:
        model = self.model
        if not self.phases:
            raise ValueError("a step needs at least one phase")
        for phase in self.phases:
            if len(phase.locked) != model.n_limits:
                raise ValueError(f"each phase needs {model.n_limits} limit modes, got {phase.locked}")
        missing = [c for c in model.control_names if c not in self.control_bounds]
        unknown = [c for c in self.control_bounds if c not in model.control_names]
        if missing or unknown:
            raise ValueError(f"control bounds: missing {missing}, unknown {unknown}")
        for name, (lo, hi) in self.control_bounds.items():
            if not lo <= hi:
                raise ValueError(f"control {name}: lower bound {lo} > upper bound {hi}")
        lo, hi = self.duration_bounds
        if not 0 < lo <= hi:
            raise ValueError(f"duration bounds must satisfy 0 < lower <= upper, got {self.duration_bounds}")
        unknown_torques = [n for n in self.torque_weights if n not in model.torque_names]
        if unknown_torques:
            raise ValueError(f"unknown torque(s) {unknown_torques}; known: {model.torque_names}")
        if not self.limit_margin >= 0:
            raise ValueError(f"limit_margin must be >= 0, got {self.limit_margin}")
        if not self.torque_margin >= 0:
            raise ValueError(f"torque_margin must be >= 0, got {self.torque_margin}")
        if not self.min_step_length >= 0:
            raise ValueError(f"min_step_length must be >= 0, got {self.min_step_length}")
        if self.clearance not in ("everywhere", "when_armed"):
            raise ValueError(f"clearance must be 'everywhere' or 'when_armed', got {self.clearance!r}")
        if self.passing_clearance and (self.swing_strike_ahead is None or not self.passing_clearance > 0):
            raise ValueError(f"passing_clearance needs swing_strike_ahead and a value > 0, got {self.passing_clearance}")
        if self.swing_strike_ahead is not None and not (
                self.swing_strike_ahead >= 0 and "swing_knee" in getattr(model, "limit_names", ())):
            raise ValueError(f"swing_strike_ahead needs a 'swing_knee' limit and a value >= 0, got {self.swing_strike_ahead}")

    @property
    def intervals(self) -> int:
        return sum(p.intervals for p in self.phases)


def step_layout(problem: StepProblem) -> Layout:
    model = problem.model
    nx = 2 * model.n_q
    layout = Layout()
    for i, phase in enumerate(problem.phases):
        n_points = problem.method.n_points(phase.intervals)
        layout.add(f"X{i}", (n_points, nx))
        layout.add(f"A{i}", (n_points, model.n_q))
        if model.n_limits:
            upper = np.where(phase.locked, np.inf, 0.0)
            layout.add(f"W{i}", (n_points, model.n_limits), lower=torque_lower_bounds(problem, i, n_points),
                       upper=np.tile(upper, (n_points, 1)))
        layout.add(f"T{i}", (1, 1), lower=MIN_PHASE_DURATION, upper=problem.duration_bounds[1])
    bounds = np.array([problem.control_bounds[c] for c in model.control_names], dtype=float)
    layout.add("P", (1, len(model.control_names)), lower=bounds[:, 0], upper=bounds[:, 1])
    return layout


def build_step_nlp(problem: StepProblem, kinds: list[str] | None = None) -> NLP:
    """The NLP of ``problem``; its parameters are (speed m/s, step length m), and the
    slope (rad) with ``problem.slope_parameter``. ``kinds``, if given, is filled with the
    kind of each constraint row (e.g. 'swing-foot clearance'), to read multipliers by."""
    model, method = problem.model, problem.method
    layout = step_layout(problem)
    w, v = layout.symbols()
    P = v["P"].T
    parameters = ca.MX.sym("parameters", len(parameter_names(problem)))
    speed, step_length = parameters[0], parameters[1]
    gravity = gravity_change(model) if problem.slope_parameter else None
    A_rows = ca.DM(model.limit_rows)
    n_q, phases = model.n_q, problem.phases
    c = ConstraintRows()

    durations = [v[f"T{i}"] for i in range(len(phases))]
    total = sum(durations[1:], durations[0])
    c.kind = "period bounds"
    c.bounded(total, *problem.duration_bounds)
    cost_integral = 0
    states, torques_all, derivatives = [], [], []
    for i, phase in enumerate(phases):
        X, Acc = v[f"X{i}"], v[f"A{i}"]
        n_points = X.shape[0]
        W = v[f"W{i}"] if model.n_limits else ca.MX(n_points, 0)
        h = durations[i] / phase.intervals
        P_rep = ca.repmat(P, 1, n_points)
        F = ca.horzcat(X[:, n_q:], Acc)
        c.kind = "collocation"
        c.equal(ca.vec(method.defects(X, F, h)))
        residual = model.dynamics_residual.map(n_points)(X.T, Acc.T, P_rep, W.T)
        if gravity is not None:
            residual = residual - gravity.map(n_points)(X.T, parameters[2])
        c.kind = "equations of motion"
        c.equal(ca.vec(residual))
        lower = limit_lower_bounds(problem, i, n_points)
        for j, locked in enumerate(phase.locked):
            c.kind = f"limit {j} {'held' if locked else 'not crossed'} in phase {i}"
            if locked:
                c.equal(Acc @ A_rows[j, :].T)
            else:
                c.bounded(X[:, :n_q] @ A_rows[j, :].T, lower[:, j], np.inf)
        torques = model.torques.map(n_points)(X.T, P_rep).T
        for j, name in enumerate(model.torque_names):
            weight = problem.torque_weights.get(name, 0.0)
            if weight:
                cost_integral += weight * method.quadrature(torques[:, j] ** 2, h)
        states.append(X)
        torques_all.append(torques)
        derivatives.append(F)

    _phase_transitions(c, model, phases, states, v, problem.swing_strike_ahead)
    x_end, x_start = states[-1][-1, :].T, states[0][0, :].T
    value_end, armed_end = model.heel_strike(x_end)
    c.kind = "heel strike"
    c.equal(value_end)
    c.at_least(armed_end - ARMED_MARGIN)
    _periodicity(c, model, phases, x_end, x_start, P)
    shift = model.origin_shift(x_end)
    c.kind = "targets"
    if problem.target_step_length:
        c.equal(shift - step_length)
    if problem.target_speed:
        c.equal(shift - speed * total)
    else:
        c.at_least(shift - problem.min_step_length)
    _clearance(c, model, problem.clearance, states, problem.clearance_margin,
               LIMIT_MARGIN_EDGE * method.points_per_interval,
               (problem.passing_clearance, problem.swing_strike_ahead or 0.0))

    cost = cost_integral / total if isinstance(cost_integral, ca.MX) else ca.MX(0)
    if problem.impulse_weight:
        iota = P[model.control_names.index("iota")]
        cost = cost + problem.impulse_weight * ca.fmax(iota, 0) ** problem.impulse_power

    g, lbg, ubg = c.stacked()
    if kinds is not None:
        kinds.extend(c.kinds)
    outputs = {"step_length": shift, "duration": total}
    for i in range(len(phases)):
        outputs[f"F{i}"] = derivatives[i]
        outputs[f"torques{i}"] = torques_all[i]
    return NLP(layout, w, parameters, cost, g, lbg, ubg, outputs)


def parameter_names(problem: StepProblem) -> tuple[str, ...]:
    """Names of the NLP parameters of ``problem``, in order."""
    return PARAMETER_NAMES + ((SLOPE_PARAMETER,) if problem.slope_parameter else ())


def torque_lower_bounds(problem: StepProblem, i: int, n_points: int) -> np.ndarray:
    """(n_points, n_limits) lower bounds of the constraint torques tau_v at the points of
    phase ``i``: ``torque_margin`` for a limit locked in the phase at points more than
    ``LIMIT_MARGIN_EDGE`` intervals from both phase ends, else 0. Why: an optimum whose
    tau_v >= 0 is active at one point mid-phase (the knee barely held) is a grazing
    release: the exact flow releases the knee there (tau_v reaches zero) and it strikes
    the limit again a few ms later, another event sequence (KW 5 km/h 0.7 m level,
    strike-release: release, re-lock 0.01 s apart mid-stance); a margin far above the
    transcription's torque error keeps the exact flow locked. At the ends tau_v may be
    small by design (a release at the phase end, the knee strike that starts it)."""
    n = problem.model.n_limits
    lower = np.zeros((n_points, n))
    locked = np.array(problem.phases[i].locked, bool)
    edge = LIMIT_MARGIN_EDGE * problem.method.points_per_interval
    if problem.torque_margin and n_points > 2 * (edge + 1):
        lower[edge + 1:n_points - 1 - edge, locked] = problem.torque_margin
    return lower


def limit_lower_bounds(problem: StepProblem, i: int, n_points: int) -> np.ndarray:
    """(n_points, n_limits) lower bounds of a_j^T u at the points of phase ``i``: the
    margin for a limit that the knee sequence locks in some phase (it is meant to be
    reached only by a knee strike, so touching it anywhere else is the grazing fake), 0
    for one it never locks (the ``free`` family rests its stance knee on the limit: with
    the margin its 4.3 deg gait cost 0.088 instead of 0.0609, a different, real optimum);
    and 0 within ``LIMIT_MARGIN_EDGE`` intervals of an end of the phase where limit j may
    be touched by design: reached at its end (locked in the next phase), released at its
    start (locked in the previous phase), and at the heel strike, i.e. the end of the
    last phase and the start of the first (a knee straight at contact). With
    ``problem.unlocked_margin`` a limit the sequence never locks gets the margin too when
    it locks another limit (bent-contact's swing knee: its optima graze that limit at the
    legs' passing with the swing foot on the ground, and the exact flow strikes it there,
    ``bench.gaits_uphill_energy``).
    """
    model, phases = problem.model, problem.phases
    n = model.n_limits
    locked_somewhere = np.array([any(phase.struck[j] for phase in phases) for j in range(n)], bool)
    if problem.unlocked_margin and locked_somewhere.any():
        locked_somewhere[:] = True
    lower = np.where(locked_somewhere, float(problem.limit_margin), 0.0) * np.ones((n_points, 1))
    if not problem.limit_margin or not n:
        return lower
    at_start = np.ones(n, bool) if i == 0 else np.array(phases[i - 1].locked, bool) | phases[i].struck
    at_end = np.ones(n, bool) if i == len(phases) - 1 else np.array(phases[i + 1].struck, bool)
    edge = LIMIT_MARGIN_EDGE * problem.method.points_per_interval
    lower[:edge + 1, at_start] = 0.0
    lower[n_points - 1 - edge:, at_end] = 0.0
    return lower


def _phase_transitions(c, model, phases, states, v, swing_ahead: float | None = None) -> None:
    """Knee strikes (free -> locked, impulsive stop (4.6)) and releases (locked -> free);
    a swing-knee strike with the swing foot >= ``swing_ahead`` m ahead (if given)."""
    n_q = model.n_q
    A_rows = ca.DM(model.limit_rows)
    c.kind = "knee strikes and releases"
    for i in range(1, len(phases)):
        before, after = phases[i - 1], phases[i]
        x_end = states[i - 1][-1, :].T
        x_next = states[i][0, :].T
        flags = ca.DM([1.0 if lock else 0.0 for lock in after.struck])
        c.equal(model.limit_stop(x_end, flags) - x_next)
        for j, (was, now) in enumerate(zip(before.locked, after.struck)):
            if now and not was:
                c.equal(A_rows[j, :] @ x_end[:n_q])
                c.at_most(A_rows[j, :] @ x_end[n_q:])
                if swing_ahead is not None and model.limit_names[j] == "swing_knee":
                    c.kind = "swing-knee strike after the legs pass"
                    c.at_least(model.heel_strike(x_end)[1] - swing_ahead)
                    c.kind = "knee strikes and releases"
            elif was and not now:
                c.equal(v[f"W{i - 1}"][-1, j])


def _periodicity(c, model, phases, x_end, x_start, P) -> None:
    """x_start = stop_{locked in phase 0}(impact(x_end)), consistent with the simulator."""
    n_q = model.n_q
    A_rows = ca.DM(model.limit_rows)
    x_impact = model.impact(x_end, P)
    c.kind = "periodicity"
    first, last = phases[0], phases[-1]
    flags = ca.DM([1.0 if lock else 0.0 for lock in first.locked])
    c.equal((model.limit_stop(x_impact, flags) if model.n_limits else x_impact) - x_start)
    for j, locked in enumerate(first.locked):
        came_locked = last.locked[model.limit_relabel[j]]
        if locked:
            if not came_locked:
                c.equal(A_rows[j, :] @ x_impact[:n_q])
            c.at_most(A_rows[j, :] @ x_impact[n_q:])
        elif came_locked:
            c.at_least(A_rows[j, :] @ x_start[n_q:])


def _clearance(c, model, clearance, states, margin: float = 0.0, edge: int = 0,
               passing: tuple[float, float] = (0.0, 0.0)) -> None:
    """Swing foot above ground at every point but the first and the last of the step (by
    ``margin`` m where armed, ramped in over ``ARMED_RAMP`` m, but in the last ``edge`` points;
    by ``passing`` = (c, d): c m within d m of the stance foot, ramped out over ``ARMED_RAMP``)."""
    c.kind = "swing-foot clearance"
    stacked = ca.vertcat(*states)
    interior = stacked[1:-1, :]
    values, armed = model.heel_strike.map(interior.shape[0])(interior.T)
    if passing[0]:
        inside = (passing[1] + ARMED_RAMP - ca.fabs(armed)) / ARMED_RAMP
        values = values - passing[0] * ca.fmin(ca.fmax(inside, 0), 1)
    if margin:
        ramp = ca.fmin(ca.fmax(armed / ARMED_RAMP, 0), 1) * np.r_[np.ones(interior.shape[0] - edge), np.zeros(edge)][None, :]
        values = values - margin * ramp
    if clearance == "everywhere":
        c.at_least(values.T)
    else:
        c.at_least((values * ca.fmax(armed, 0)).T)
