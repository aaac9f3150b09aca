"""Energy audit of one Kneed Walker stride: where the energy that lifts the walker uphill
comes from (issue 16 item 5: why the thesis family needs negative gains uphill).

Per unit body mass (the model's masses are fractions: J/kg = m^2/s^2). The stride from
``x0`` (just after a heel strike) is simulated exactly (``ocp.stride.stride``, events
located); each smooth segment between its events is integrated again with the work of
every spring and damper as extra states, so the works are exact integrals, not sums over
samples. The joint torques are those of ``dynamics.walkers.kneed`` (written out here
again, independently, and split into spring and damper parts); a torque acting on part
``on`` against part ``against`` does work at the rate tau (omega_on - omega_against):

  stance knee  spring -kK1 q1, damper -dK1 q1'          q1 = phiT1 - phiS1
  swing knee   spring -kK2 (q2 - phi0K2), damper -dK2 q2'   q2 = phiT2 - phiS2
  hip          spring -kH (phiT1 - phiT2)                 rate phiT1' - phiT2'
  torso        spring -kTo (phiTo - phi0To), damper -dTo phiTo'   rate phiTo' - phiT1'

(the torso damper acts on the torso's absolute rate but is reacted at the stance hip, so
even a positive dTo can put energy in). Events: a knee striking its limit loses kinetic
energy (4.6), a release none; the heel strike's change of kinetic energy is split into the
toe-off impulse's part (the same impact with iota = 0 gives the collision alone) and the
collision. Balance (checked, ``residual``): works + event changes = energy to climb the
step, M g sin(slope) times the stance origin's advance, plus the change of kinetic and
potential energy in the walker's own stance frame from x0 to the state after the heel
strike (0 on a cyclic gait; the balance holds for any stride).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from ocp.hybrid_events import HybridEvents, Recorder, handle_event
from ocp.stride import stride

WORK_TERMS = ("stance_knee_spring", "stance_knee_damper", "swing_knee_spring", "swing_knee_damper",
              "hip_spring", "torso_spring", "torso_damper")
"""The work terms of a stride (J/kg), in the order of ``_powers``."""


def _powers(model) -> ca.Function:
    """(x, p) -> the power (W/kg) of each ``WORK_TERMS`` torque."""
    x, p = ca.SX.sym("x", 10), ca.SX.sym("p", len(model.control_names))
    u, ud = x[:5], x[5:]
    c = dict(zip(model.control_names, ca.vertsplit(p)))
    q1, r1 = u[1] - u[2], ud[1] - ud[2]
    q2, r2 = u[3] - u[4] - c["phi0K2"], ud[3] - ud[4]
    torso_rate = ud[0] - ud[1]
    powers = ca.vertcat(
        -c["kK1"] * q1 * r1, -c["dK1"] * r1 * r1,
        -c["kK2"] * q2 * r2, -c["dK2"] * r2 * r2,
        -c["kH"] * (u[1] - u[3]) * (ud[1] - ud[3]),
        -c["kTo"] * (u[0] - c["phi0To"]) * torso_rate, -c["dTo"] * ud[0] * torso_rate)
    return ca.Function("powers", [x, p], [powers])


def _energy(model, x: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    kinetic, gravity, _ = model.energy(x, p)
    return float(kinetic), float(gravity)


def energy_audit(model, x0: np.ndarray, p: np.ndarray, t_max: float = 5.0) -> dict:
    """The stride's energy budget (J/kg): ``segments`` (per smooth segment: start and end
    time s, which knees are locked, each term's work, the change of kinetic + potential
    energy, and ``mismatch``: |state at the segment's end - the simulation's| as a check
    of the replay), ``events`` (kind, time, change of kinetic energy; the heel strike
    split into ``impulse`` and ``collision``), ``totals`` per term over the stride,
    ``climb`` = M g sin(slope) times the step length, ``stored_change`` (see the module
    docstring), ``residual`` of the balance and ``periodicity`` = max |x+ - x0|."""
    p = np.asarray(p, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    s = stride(model, x0, p, t_max=t_max)
    powers = _powers(model)
    hybrid = HybridEvents(model, p, limits=True)
    x = hybrid.settle_limits(x0)
    t, segments, events = 0.0, [], []
    n_terms = len(WORK_TERMS)
    for event in s.trajectory.events:
        active = hybrid.active.copy()
        if event.time > t:
            def rhs(_t, y, active=active):
                xdot = np.asarray(model.ode_limited(y[:10], p, active)[0]).ravel()
                return np.concatenate([xdot, np.asarray(powers(y[:10], p)).ravel()])
            sol = solve_ivp(rhs, (t, event.time), np.concatenate([x, np.zeros(n_terms)]), method="DOP853",
                            rtol=1e-11, atol=1e-12)
            x_end, work = sol.y[:10, -1], sol.y[10:, -1]
            (k0, v0), (k1, v1) = _energy(model, x, p), _energy(model, x_end, p)
            segments.append(dict(start_s=t, end_s=event.time, locked=[bool(a) for a in active],
                                 work=dict(zip(WORK_TERMS, map(float, work))), mechanical_change=(k1 + v1) - (k0 + v0),
                                 mismatch=float(np.max(np.abs(x_end - event.x_minus)))))
        kinetic_minus = _energy(model, event.x_minus, p)[0]
        entry = dict(kind=event.kind, time_s=event.time,
                     kinetic_change=_energy(model, event.x_plus, p)[0] - kinetic_minus)
        if event.kind == "heel_strike":
            no_push = p.copy()
            no_push[list(model.control_names).index("iota")] = 0.0
            collision = _energy(model, np.asarray(model.impact(event.x_minus, no_push)).ravel(), p)[0] - kinetic_minus
            entry.update(collision=collision, impulse=entry["kinetic_change"] - collision)
            events.append(entry)
            break
        events.append(entry)
        # the simulator's own limit handling, so that the active set is its (a knee that
        # strikes its limit and is pulled off it at once is stopped but not held)
        index = 1 + list(model.limit_names).index(event.kind.split(":", 1)[1])
        t, (x, _) = event.time, handle_event(hybrid, Recorder(event.time, event.x_minus), index, event.time,
                                             event.x_minus)
    totals = {term: sum(seg["work"][term] for seg in segments) for term in WORK_TERMS}
    heel = events[-1]
    limit_loss = sum(e["kinetic_change"] for e in events[:-1])
    slope = model.params.slope
    climb = sum(part.mass for part in model.parts) * model.params.gravity * math.sin(slope) * s.step_length
    # kinetic + potential energy (own stance frame) after the step minus before: 0 on a cyclic gait
    stored = sum(_energy(model, s.x_plus, p)) - sum(_energy(model, x0, p))
    supplied = sum(totals.values()) + limit_loss + heel["kinetic_change"]
    return dict(period_s=s.period, step_length_m=s.step_length, segments=segments, events=events, totals=totals,
                limit_strikes=limit_loss, impulse=heel["impulse"], collision=heel["collision"], climb=climb,
                stored_change=stored, residual=supplied - climb - stored,
                periodicity=float(np.max(np.abs(s.x_plus - x0))))


def audit_summary(audit: dict) -> dict:
    """The audit's stride totals only (what a report table prints)."""
    keep = ("period_s", "step_length_m", "totals", "limit_strikes", "impulse", "collision", "climb", "stored_change",
            "residual", "periodicity")
    return {k: audit[k] for k in keep} | {"max_mismatch": max(seg["mismatch"] for seg in audit["segments"])}


def transcription_audit(model, problem, values) -> dict:
    """The same budget on a transcribed step (``values``: the NLP's unpacked iterate, X{i},
    T{i}, P) instead of a simulated stride: per phase the works as the method's own
    quadrature of the powers at its points and the change of kinetic + potential energy;
    the jumps between phases (a knee striking its limit) and the heel strike (impact of the
    last point, split as in ``energy_audit``) from the states on either side. For an
    optimum that does not re-simulate (the exact flow takes other events), this is the
    optimum's own motion; ``residual`` is then the quadrature's and the defects' error.
    ``cost``: each term of the cost (4.9) of the step (the problem's weights)."""
    p = np.asarray(values["P"], dtype=float).ravel()
    powers = _powers(model)
    phases, jumps = [], []
    previous = None
    squared = dict.fromkeys(model.torque_names, 0.0)
    for i, phase in enumerate(problem.phases):
        X = np.asarray(values[f"X{i}"], dtype=float)
        h = float(np.asarray(values[f"T{i}"]).squeeze()) / phase.intervals
        P_rep = np.tile(p, (X.shape[0], 1)).T
        rates = np.asarray(powers.map(X.shape[0])(X.T, P_rep)).T
        work = [float(problem.method.quadrature(ca.DM(rates[:, k]), h)) for k in range(len(WORK_TERMS))]
        tau = np.asarray(model.torques.map(X.shape[0])(X.T, P_rep)).T
        for j, name in enumerate(model.torque_names):
            squared[name] += float(problem.method.quadrature(ca.DM(tau[:, j] ** 2), h))
        (k0, v0), (k1, v1) = _energy(model, X[0], p), _energy(model, X[-1], p)
        phases.append(dict(locked=[bool(a) for a in phase.locked], duration_s=h * phase.intervals,
                           work=dict(zip(WORK_TERMS, work)), mechanical_change=(k1 + v1) - (k0 + v0)))
        if previous is not None:
            jumps.append(_energy(model, X[0], p)[0] - _energy(model, previous, p)[0])
        previous = X[-1]
    x_start, x_end = np.asarray(values["X0"], dtype=float)[0], previous
    no_push = p.copy()
    no_push[list(model.control_names).index("iota")] = 0.0
    kinetic_minus = _energy(model, x_end, p)[0]
    x_plus = np.asarray(model.impact(x_end, p)).ravel()
    heel = _energy(model, x_plus, p)[0] - kinetic_minus
    collision = _energy(model, np.asarray(model.impact(x_end, no_push)).ravel(), p)[0] - kinetic_minus
    step = float(model.origin_shift(x_end))
    climb = sum(part.mass for part in model.parts) * model.params.gravity * math.sin(model.params.slope) * step
    totals = {term: sum(ph["work"][term] for ph in phases) for term in WORK_TERMS}
    stored = sum(_energy(model, x_plus, p)) - sum(_energy(model, x_start, p))
    supplied = sum(totals.values()) + sum(jumps) + heel
    period = sum(ph["duration_s"] for ph in phases)
    iota = p[list(model.control_names).index("iota")]
    cost = {name: problem.torque_weights.get(name, 0.0) * value / period for name, value in squared.items()}
    cost["impulse"] = problem.impulse_weight * max(iota, 0.0) ** problem.impulse_power
    return dict(period_s=period, step_length_m=step, phases=phases, cost=cost,
                phase_jumps=jumps, totals=totals, limit_strikes=sum(jumps), impulse=heel - collision,
                collision=collision, climb=climb, stored_change=stored, residual=supplied - climb - stored,
                periodicity=float(np.max(np.abs(x_plus - x_start))))
