"""Per-solution diagnosis of a step optimum against its exact flow (``bench.gaits_exact``,
``bench.gaits_thesis_gains``): the exact flow's events from the transcription's first state
beside the phase boundaries, the state error at each phase end, the least knee-limit
distance (rad) and swing-foot clearance (m) at and between the collocation points (the
method's interpolant, ``SAMPLES`` per interval), the growth rate of the linearised dynamics
per phase (1/s; also with the stance knee's gains set to 0 at the same states), the largest
multipliers per constraint kind, and the judge's verdict."""

from __future__ import annotations

import numpy as np

from ocp.hybrid_events import HybridEvents
from ocp.stride import NoHeelStrike, stride
from problems.gaits.judge import judge

SAMPLES = 8
"""Interpolant samples per interval of the between-point check."""
STANCE_KNEE_GAINS = ("kK1", "dK1")
"""Kneed Walker stance-knee spring and damper gains, set to 0 for the growth comparison."""


def diagnose(model, problem, solution) -> dict:
    """Events of the exact flow from the transcription's first state vs the transcription's
    phase boundaries, and the least knee-limit distance (rad) and swing-foot clearance (m)
    at the points and between them (the method's interpolant), each as [value, time s]."""
    values = solution.values
    phases = problem.phases
    durations = [float(np.asarray(values[f"T{i}"]).squeeze()) for i in range(len(phases))]
    boundaries = np.cumsum(durations)
    out = dict(phase_ends=[round(float(b), 5) for b in boundaries],
               phase_locked=[list(p.locked) for p in phases])
    x_ocp = np.asarray(values["X0"])[0]
    p = np.asarray(values["P"]).ravel()
    try:
        flow = stride(model, x_ocp, p, t_max=3 * float(boundaries[-1]) + 1.0)
        out["flow_events"] = [[round(e.time, 5), e.kind] for e in flow.trajectory.events]
        events = []
        for e in flow.trajectory.events:   # a strike located twice at one time is one event
            if not (events and e.kind == events[-1].kind and abs(e.time - events[-1].time) < 1e-9):
                events.append(e)
        if len(events) == len(phases):   # one event per phase end: the state error there
            out["error_at_phase_ends"] = [float(np.max(np.abs(e.x_minus - np.asarray(values[f"X{i}"])[-1])))
                                          for i, e in enumerate(events)]
        out["transcription_error"] = float(np.max(np.abs(flow.x_plus - x_ocp)))
        out["flow_step_length"] = flow.step_length
    except (NoHeelStrike, RuntimeError) as exc:
        out["flow_events"] = f"re-simulation failed ({exc})"
    n_q = model.n_q
    rows = np.asarray(model.limit_rows)
    least = {"points": {}, "between": {}}
    starts = np.concatenate([[0.0], boundaries[:-1]])

    def keep(where: str, name: str, values: np.ndarray, times: np.ndarray) -> None:
        k = int(np.argmin(values))
        if name not in least[where] or values[k] < least[where][name][0]:
            least[where][name] = [float(values[k]), round(float(times[k]), 5)]

    for i, phase in enumerate(phases):
        X = np.asarray(values[f"X{i}"])
        F = np.hstack([X[:, n_q:], np.asarray(values[f"A{i}"])])
        s = problem.method.point_times(phase.intervals) * durations[i]
        dense_t = np.linspace(0.0, durations[i], SAMPLES * phase.intervals + 1)
        dense = problem.method.interpolate(s, X, F, dense_t)
        for where, states, times in (("points", X, s), ("between", dense, dense_t)):
            times = times + starts[i]
            for j in range(model.n_limits):
                if not phase.locked[j]:
                    keep(where, f"limit {j}", states[:, :n_q] @ rows[j], times)
            lo = 1 if i == 0 else 0
            hi = len(states) - 1 if i == len(phases) - 1 else len(states)
            if hi > lo:
                clear = np.array([float(np.asarray(model.heel_strike(x)[0]).squeeze()) for x in states[lo:hi]])
                keep(where, "clearance", clear, times[lo:hi])
    at_points, between = least["points"], least["between"]
    # the same states with the stance knee's spring and damper off: how much of the growth they make
    passive = p.copy()
    passive[[list(model.control_names).index(c) for c in STANCE_KNEE_GAINS if c in model.control_names]] = 0.0
    out["growth_per_phase_stance_knee_gains_0"] = [
        round(growth(model, passive, np.asarray(values[f"X{i}"]), phase.locked), 2) for i, phase in enumerate(phases)]
    out["growth_per_phase"] = [round(growth(model, p, np.asarray(values[f"X{i}"]), phase.locked), 2)
                               for i, phase in enumerate(phases)]
    out["least_at_points"], out["least_between_points"] = at_points, between
    return out


def pressing(kinds: list[str], solution) -> dict[str, float]:
    """Largest |IPOPT multiplier| per constraint kind (what the optimum is pressed against)."""
    lam = np.abs(np.asarray(solution.lam_g).ravel())
    out: dict[str, float] = {}
    for kind, value in zip(kinds, lam):
        out[kind] = max(out.get(kind, 0.0), float(value))
    return {k: round(v, 4) for k, v in sorted(out.items(), key=lambda kv: -kv[1])[:6]}


def growth(model, p: np.ndarray, states: np.ndarray, locked) -> float:
    """Largest real part (1/s) of the eigenvalues of the limited dynamics' Jacobian df/dx
    at ``states`` with the limits ``locked`` held: how fast a state error grows there (an
    error e^(growth t) times larger after t s, to first order)."""
    events = HybridEvents(model, p, True)
    events.active = np.array(locked, float)
    jacobian = events.derivatives()
    return max(float(np.max(np.linalg.eigvals(np.asarray(jacobian(x, events.active)[1])).real)) for x in states)


def summary(request, model, problem, solution, seconds: float, kinds: list[str] | None = None) -> dict:
    """IPOPT outcome, the judge's verdict and numbers, knee bend at contact (deg), torso
    lean (deg, forward positive, from the slope normal), controls and the diagnosis."""
    row = dict(status=solution.status, iterations=solution.iterations, seconds=round(seconds, 2),
               cost=solution.cost)
    if solution.success:
        gait = judge(request, model, problem, solution)
        x = gait.states
        row.update(verdict=gait.status, reason=gait.reason, transcription_error=gait.transcription_error,
                   resim_error=gait.resim_error,
                   max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None,
                   knee_at_contact_deg=float(np.degrees(x[-1, 3] - x[-1, 4])),
                   torso_lean_deg=float(-(np.degrees(np.mean(x[:, 0])) + request.slope_deg)),
                   controls={k: float(v) for k, v in gait.controls.items()})
        row["diagnosis"] = diagnose(model, problem, solution)
    if kinds:
        row["largest_multipliers"] = pressing(kinds, solution)
    return row
