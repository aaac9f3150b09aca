"""The thesis's approach to one Kneed Walker gait, as the baseline of ``bench.gaits``:
single shooting with fixed-step RK4 (dt = 1/300 s) through the hybrid dynamics
(``ocp.simulate_rk4.simulate_rk4``: knee stops and locks, heel strike), forward-difference
gradients, scipy SLSQP over the post-strike state x0 (10) and the 10 controls; equality
constraints periodicity x_plus - x0 = 0, step length and speed of ``REQUEST``; cost (4.9)
0.62 iota^1.5 + sum_j a_j / T int tau_j^2 dt. ``evaluate`` gives any answer the same
yardsticks (adaptive re-simulation, RK4 cost at a fine step). Times are wall-clock
seconds; costs per unit body mass as in the thesis.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.optimize import minimize

from ocp.simulate_rk4 import simulate_rk4
from ocp.stride import NoHeelStrike, stride
from problems.gaits.request import GaitRequest
from problems.gaits.walkers import KNEED

REQUEST = GaitRequest(model="kneed", slope_deg=4.3, speed_kmh=5.0, step_length=0.7)
DT = 1 / 300          # s, baseline RK4 step (the thesis used 1/30 s for tracking)
FINE_DT = 1 / 3000    # s, RK4 step of the common cost re-evaluation
T_END = 2.0           # s, a step without heel strike by then is a failed evaluation
FAIL_COST, FAIL_RESIDUAL = 10.0, 10.0
FD_STEP = 1e-7        # relative forward-difference step
CHECK_MAX_STEP = 0.01  # s, adaptive re-simulation cross-check
STATE_BOUNDS = [(-math.pi, math.pi)] * 5 + [(-30.0, 30.0)] * 5   # rad, rad/s


class OutOfTime(Exception):
    """The baseline's wall-time budget ran out."""


def step(model, x0, p, dt):
    """One RK4 step from x0: cost (4.9), period s, step length m, x_minus, x_plus, events; or None."""
    try:
        trajectory = simulate_rk4(model, x0, p, t_end=T_END, dt=dt, max_impacts=1)
    except (RuntimeError, np.linalg.LinAlgError, FloatingPointError):
        return None
    if not trajectory.heel_strikes:
        return None
    strike = trajectory.heel_strikes[0]
    # the last sample is x_plus; everything before it is the step up to the impact
    times, states = trajectory.times[:-1], trajectory.states[:-1]
    if not (np.all(np.isfinite(states)) and strike.time > 0):
        return None
    tau = np.asarray(model.torques.map(len(times))(states.T, np.tile(np.asarray(p, float)[:, None], len(times))))
    integral = sum(KNEED.torque_weights[name] * np.trapezoid(tau[j] ** 2, times)
                   for j, name in enumerate(model.torque_names))
    iota = float(p[list(model.control_names).index("iota")])
    cost = KNEED.impulse_weight * max(iota, 0.0) ** KNEED.impulse_power + integral / strike.time
    return dict(cost=float(cost), period=float(strike.time), step_length=float(model.origin_shift(strike.x_minus)),
                x_minus=strike.x_minus, x_plus=strike.x_plus, events=_events(trajectory))


def _events(trajectory) -> list[str]:
    return [f"{e.kind}@{e.time:.6f}" for e in trajectory.events]


class Shooting:
    """The thesis's single-shooting NLP over z = (x0, p); one RK4 simulation per point,
    shared by the cost and the constraints (every evaluation is cached); forward differences
    for all gradients."""

    def __init__(self, model, dt: float, budget_s: float):
        self.model, self.dt, self.budget_s = model, dt, budget_s
        self.speed, self.length = REQUEST.speed_kmh / 3.6, REQUEST.step_length
        self.bounds = STATE_BOUNDS + [KNEED.control_bounds[c] for c in model.control_names]
        self.simulations = self.failed = self.gradients = 0
        self._values: dict[bytes, np.ndarray] = {}
        self._jacobians: dict[bytes, np.ndarray] = {}
        self.start = time.perf_counter()

    def values(self, z: np.ndarray) -> np.ndarray:
        """(cost, x_plus - x0 (10), step length - 0.7 m, speed - 5/3.6 m/s)."""
        key = z.tobytes()
        if key not in self._values:
            if time.perf_counter() - self.start > self.budget_s:
                raise OutOfTime
            self.simulations += 1
            r = step(self.model, z[:10], z[10:], self.dt)
            if r is None:
                self.failed += 1
                out = np.r_[FAIL_COST, np.full(12, FAIL_RESIDUAL)]
            else:
                out = np.r_[r["cost"], r["x_plus"] - z[:10], r["step_length"] - self.length,
                            r["step_length"] / r["period"] - self.speed]
            self._values[key] = out
        return self._values[key]

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        key = z.tobytes()
        if key not in self._jacobians:
            self.gradients += 1
            f0 = self.values(z)
            columns = []
            for i, (lo, hi) in enumerate(self.bounds):
                h = FD_STEP * max(1.0, abs(z[i]))
                h = -h if z[i] + h > hi else h
                zi = z.copy()
                zi[i] += h
                columns.append((self.values(zi) - f0) / h)
            self._jacobians = {key: np.column_stack(columns)}
        return self._jacobians[key]

    def _violation(self, z: np.ndarray) -> float:
        return float(np.max(np.abs(self.values(z)[1:])))

    def solve(self, z0: np.ndarray, max_iter: int) -> dict:
        z0 = np.clip(np.asarray(z0, float), [b[0] for b in self.bounds], [b[1] for b in self.bounds])
        self.start = time.perf_counter()
        iterates = [z0]
        constraint = dict(type="eq", fun=lambda z: self.values(z)[1:], jac=lambda z: self.jacobian(z)[1:])
        try:
            res = minimize(lambda z: self.values(z)[0], z0, jac=lambda z: self.jacobian(z)[0], method="SLSQP",
                           bounds=self.bounds, constraints=[constraint], callback=lambda z: iterates.append(z.copy()),
                           options=dict(maxiter=max_iter, ftol=1e-10))
            z, message, success, nit = res.x, str(res.message), bool(res.success), int(res.nit)
        except OutOfTime:
            wall = time.perf_counter() - self.start
            self.budget_s = math.inf
            # the accepted iterate (SLSQP callback) closest to feasible, failed steps included
            z = min(iterates, key=self._violation)
            message = (f"wall-time budget of {wall:.0f} s ran out; best of {len(iterates)} iterates "
                       f"(#{next(i for i, zk in enumerate(iterates) if zk is z)}) by constraint violation")
            success, nit = False, len(iterates) - 1
        else:
            wall = time.perf_counter() - self.start
        self.start, self.budget_s = time.perf_counter(), math.inf
        v = self.values(z)
        return dict(wall_s=wall, converged=success, message=message, iterations=nit, simulations=self.simulations,
                    failed_simulations=self.failed, gradients=self.gradients, cost=float(v[0]),
                    constraint_violation=float(np.max(np.abs(v[1:]))), x0=z[:10].tolist(),
                    controls=dict(zip(self.model.control_names, z[10:].tolist())))


def evaluate(model, x0, p) -> dict:
    """The same yardsticks for any answer: adaptive re-simulation (default steps, and with
    max_step = 0.01 s so brief grazing knee-limit contacts are not stepped over), RK4 at DT
    against the adaptive one, and the cost by RK4 at DT and at FINE_DT."""
    x0, p = np.asarray(x0, float), np.asarray(p, float)
    out: dict = {}
    strides = {}
    for label, options in (("adaptive", {}), ("adaptive_max_step", dict(max_step=CHECK_MAX_STEP))):
        try:
            s = strides[label] = stride(model, x0, p, t_max=T_END + 1.0, **options)
            out[label] = dict(resim_error=float(np.max(np.abs(s.x_plus - x0))), period_s=s.period,
                              step_length_m=s.step_length, speed_kmh=3.6 * s.step_length / s.period,
                              events=_events(s.trajectory), **options)
        except (NoHeelStrike, RuntimeError) as exc:
            out[label] = dict(resim_error=None, failed=str(exc), **options)
    out["resim_error"] = out["adaptive"]["resim_error"]
    for name, dt in (("rk4", DT), ("fine", FINE_DT)):
        r = step(model, x0, p, dt)
        out[f"cost_{name}"] = None if r is None else r["cost"]
        out[f"events_{name}"] = None if r is None else r["events"]
        for label, s in strides.items():
            if r is not None:
                out[f"{name}_vs_{label}"] = dict(x_plus=float(np.max(np.abs(r["x_plus"] - s.x_plus))),
                                                 period_s=abs(r["period"] - s.period),
                                                 step_length_m=abs(r["step_length"] - s.step_length))
    return out
