"""Fixed-step RK4 simulation of hybrid walkers, as the thesis (dt = 1/30 s), with the
events and resets of ``ocp.hybrid_events`` detected per step and located by bisection.
Times in s, states in the model's coordinates (rad, rad/s)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from ocp.hybrid_events import HybridEvents, HybridModel, HybridTrajectory, Recorder, handle_event


def rk4_step(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float) -> np.ndarray:
    """One classical fourth-order Runge-Kutta step of size h."""
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def simulate_rk4(
    model: HybridModel,
    x0: np.ndarray,
    p: np.ndarray,
    t_end: float,
    dt: float = 1.0 / 30.0,
    max_impacts: int = 1,
    limits: bool = True,
    bisections: int = 40,
) -> HybridTrajectory:
    """Fixed-step RK4 (the thesis uses dt = 1/30 s) with events detected per step.

    A sign change of an event function over a step is located by bisection on the
    length of an RK4 step taken from the start of that step, then handled as in
    ``simulate``.
    """
    hybrid = HybridEvents(model, p, limits)
    x = hybrid.settle_limits(np.asarray(x0, dtype=float).ravel())
    rec = Recorder(0.0, x)
    t, impacts = 0.0, 0
    while t < t_end - 1e-12:
        h = min(dt, t_end - t)
        before = hybrid.event_values(x)
        x_new = rk4_step(hybrid.rhs, x, h)
        after = hybrid.event_values(x_new)
        crossed = np.nonzero((before > 0) & (after <= 0))[0]
        crossed = [i for i in crossed if i > 0 or hybrid.guard(x_new)[1] > 0]
        if not crossed:
            t, x = t + h, x_new
            rec.extend([t], [x])
            continue
        lo, hi = 0.0, h
        for _ in range(bisections):
            mid = 0.5 * (lo + hi)
            values = hybrid.event_values(rk4_step(hybrid.rhs, x, mid))
            lo, hi = (lo, mid) if (values[crossed] <= 0).any() else (mid, hi)
        x_event = rk4_step(hybrid.rhs, x, hi)
        values = hybrid.event_values(x_event)
        index = int(min(crossed, key=lambda i: values[i]))
        t += hi
        rec.extend([t], [x_event])
        x, struck = handle_event(hybrid, rec, index, t, x_event)
        impacts += struck
        if impacts >= max_impacts:
            return rec.result("impacts")
    return rec.result("time")
