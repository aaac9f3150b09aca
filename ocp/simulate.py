"""Adaptive simulation of hybrid walkers (scipy DOP853, order 8) with event location,
producing a hybrid trajectory (times, states, events); the events and resets are those of
``ocp.hybrid_events`` (the fixed-step RK4 of the thesis is ``ocp.simulate_rk4``).

An event is a downward zero crossing of an event function (guard, knee limit, constraint
torque). The integrator looks for sign changes between its step ends only, so a shallow
dip below zero that starts and ends within one step (a knee touching its limit at a few
mrad/s, a foot scuffing the ground) would be stepped over, and whether it is found would
depend on the step sizes (it did: the same Kneed Walker stride with and without
sensitivities took different event sequences). So the integration also stops at every
local minimum of an event function (its rate crossing zero upward); a minimum below
zero whose step began above zero has a crossing inside that step, which is then located
on the step's dense output and handled like any event.

With ``sensitivity=True`` the simulation also integrates the variational
equation dPhi/dt = (df/dx) Phi of each smooth segment (same integrator and tolerances)
and maps Phi across every event with its saltation matrix
  Xi = DR + (f+ - DR f-) grad(h)^T / (grad(h)^T f-)
(h the event function that crossed zero, R the reset, f-/f+ the vector fields before and
after), so ``HybridTrajectory.sensitivity`` is the exact derivative of the final state
with respect to the initial one, event times included (the stride map's Jacobian in one
simulation instead of 2 n re-simulations by central differences). A simulation ending on
its last heel strike ends at that event's own time, so that saltation drops f+. At a
grazing event (a limit touched with zero normal velocity, a constraint torque touching
zero) the map is not differentiable and no method gives its derivative.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ocp.hybrid_events import HybridEvents, HybridModel, HybridTrajectory, Recorder, handle_event


def simulate(
    model: HybridModel,
    x0: np.ndarray,
    p: np.ndarray,
    t_end: float,
    max_impacts: int = 1,
    limits: bool = True,
    rtol: float = 1e-11,
    atol: float = 1e-11,
    max_events: int = 200,
    max_step: float = np.inf,
    sensitivity: bool = False,
) -> HybridTrajectory:
    """Adaptive simulation (scipy DOP853, order 8) with event location.

    Integrates from ``x0`` with controls ``p`` until ``max_impacts`` heel strikes have
    happened or ``t_end`` (s) is reached. ``limits=False`` ignores joint limits (for
    conservation checks of the smooth dynamics). Each event is located by the
    integrator's dense-output root finding to machine precision. ``sensitivity``: also
    d(final state)/d(x0) (see the module docstring).
    """
    hybrid = HybridEvents(model, p, limits)
    nx = 2 * model.n_q
    x_start = np.asarray(x0, dtype=float).ravel()
    x = hybrid.settle_limits(x_start)
    phi = hybrid.reset_jacobian(x_start, impact=False) if sensitivity else None
    rec = Recorder(0.0, x)
    rhs = (lambda _t, y: hybrid.rhs_variational(y)) if sensitivity else (lambda _t, y: hybrid.rhs(y))
    t, impacts, n_events, n_minima = 0.0, 0, 0, 0
    events = _event_functions(hybrid)
    n_primary = len(events) // 2
    while t < t_end and n_events < max_events and n_minima < MINIMA_PER_EVENT * max_events:
        y = x if phi is None else np.concatenate([x, phi.ravel()])
        sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=rtol, atol=atol,
                        events=events, max_step=max_step, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"integration failed at t={sol.t[-1]:.6g}: {sol.message}")
        index = next((i for i, te in enumerate(sol.t_events) if len(te)), None) if sol.status == 1 else None
        stop = len(sol.t) - 1
        if index is not None and index >= n_primary:
            # a local minimum of event function k: below zero there, the integrator
            # stepped over its crossing, which is then located on the dense output
            index -= n_primary
            crossing = _missed_crossing(hybrid, sol, index, nx)
            n_minima += crossing is None
            if crossing is None:
                rec.extend(sol.t[1:], sol.y[:nx, 1:].T)
                t, x = float(sol.t[-1]), sol.y[:nx, -1].copy()
                phi = None if phi is None else sol.y[nx:, -1].reshape(nx, nx)
                x, phi = _step_past(hybrid, t, x, phi, rtol, atol)
                t += _NUDGE
                rec.extend([t], [x])
                continue
            stop = int(np.searchsorted(sol.t, crossing))
            sol.t[stop], sol.y[:, stop] = crossing, sol.sol(crossing)
        rec.extend(sol.t[1:stop + 1], sol.y[:nx, 1:stop + 1].T)
        t, x = float(sol.t[stop]), sol.y[:nx, stop].copy()
        if phi is not None:
            phi = sol.y[nx:, stop].reshape(nx, nx)
        if index is None:
            break
        n_events += 1
        if index == 0 and hybrid.guard(x)[1] <= 0:
            x, phi = _step_past(hybrid, t, x, phi, rtol, atol)
            t += _NUDGE
            rec.extend([t], [x])
            continue
        if phi is not None:
            f_minus, gradient = hybrid.rhs(x), hybrid.event_gradient(index, x)
        x_minus = x
        x, struck = handle_event(hybrid, rec, index, t, x)
        impacts += struck
        if phi is not None:
            # the last heel strike ends the simulation at its own (perturbed) time: no
            # flow after it, so its saltation has no f+ term
            DR = hybrid.reset_jacobian(x_minus, impact=struck)
            f_plus = np.zeros_like(x) if impacts >= max_impacts else hybrid.rhs(x)
            phi = (DR + np.outer(f_plus - DR @ f_minus, gradient) / (gradient @ f_minus)) @ phi
        if impacts >= max_impacts:
            return rec.result("impacts", phi)
    return rec.result("time", phi)


_NUDGE = 1e-9
MINIMA_PER_EVENT = 10
"""Stops at local minima of event functions allowed per allowed event."""


def _step_past(hybrid: HybridEvents, t: float, x: np.ndarray, phi: np.ndarray | None, rtol: float,
               atol: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Integrate a tiny interval past a disarmed guard crossing so it is not found again
    (the sensitivity ``phi`` with it, if any)."""
    nx = len(x)
    if phi is None:
        sol = solve_ivp(lambda _t, y: hybrid.rhs(y), (t, t + _NUDGE), x, method="DOP853", rtol=rtol, atol=atol)
        return sol.y[:, -1].copy(), None
    sol = solve_ivp(lambda _t, y: hybrid.rhs_variational(y), (t, t + _NUDGE), np.concatenate([x, phi.ravel()]),
                    method="DOP853", rtol=rtol, atol=atol)
    return sol.y[:nx, -1].copy(), sol.y[nx:, -1].reshape(nx, nx)


MISSED_DEPTH = 1e-12
"""Depth below zero (rad for a limit, m for the guard) at a local minimum of an event
function from which its crossing counts as missed by the integrator and is located."""


def _missed_crossing(hybrid: HybridEvents, sol, index: int, nx: int) -> float | None:
    """Time of the downward zero crossing of event function ``index`` within the last
    step of ``sol`` (which ended at a local minimum of it), or None when the minimum is
    not below zero, the value at the step's start is not above zero (no crossing within
    the step: it began on or beyond the boundary), or, for the guard, the guard is not
    armed at the crossing."""
    t_min, x_min = float(sol.t[-1]), sol.y[:nx, -1]
    if hybrid.event_value(x_min, index) > -MISSED_DEPTH or (index == 0 and hybrid.guard(x_min)[1] <= 0):
        return None
    def value(t: float) -> float:
        return hybrid.event_value(sol.sol(t)[:nx], index)

    t_start = float(sol.t[-2])
    if value(t_start) <= 0:
        return None
    crossing = float(brentq(value, t_start, t_min, xtol=1e-15, rtol=4 * np.finfo(float).eps))
    if index == 0 and hybrid.guard(sol.sol(crossing)[:nx])[1] <= 0:
        return None
    return crossing


def _event_functions(hybrid: HybridEvents) -> list[Callable]:
    """Terminal event functions: first each event function (guard, then per limit) crossing
    zero downward, then each one's rate crossing zero upward (its local minima)."""
    n = 1 + (hybrid.model.n_limits if hybrid.use_limits else 0)
    nx = 2 * hybrid.model.n_q
    functions = []
    for i in range(n):
        def event(_t, y, i=i):
            return hybrid.event_value(y[:nx], i)

        event.terminal = True
        event.direction = -1
        functions.append(event)
    for i in range(n):
        def minimum(_t, y, i=i):
            return hybrid.event_rate(y[:nx], i)

        minimum.terminal = True
        minimum.direction = 1
        functions.append(minimum)
    return functions
