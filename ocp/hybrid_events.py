"""The events and reset maps of a hybrid walker, shared by both integrators
(``ocp.simulate``: adaptive, with event location and sensitivities; ``ocp.simulate_rk4``:
the thesis's fixed-step RK4), and the hybrid trajectory they record.

Model-agnostic: a model provides the named CasADi Functions of
``dynamics.walkers.base.PlanarWalker`` (``ode_limited``, ``heel_strike``, ``impact``,
``origin_shift``, ``limit_values``, ``limit_stop``) and ``n_limits``/``limit_rows``.

Events handled:
  * heel strike: the guard value crosses zero downward while armed (> 0); the impact map
    (toe-off, heel strike, relabelling) is applied and the origin moves forward;
  * joint limit reached (a_j^T u - b_j crosses zero downward): the velocity into the limit
    is removed (4.6) and the limit becomes active if the forces push into it (4.7);
  * joint limit released: an active limit's constraint torque tau_v crosses zero (the
    limit can only push), after which it is inactive again.
While limits are active the accelerations hold them (4.8), and the pose is projected back
onto the active boundaries after each segment (least squares), as in the thesis.
Times in s, states (q, qdot) in the model's coordinates (rad, rad/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import casadi as ca
import numpy as np

from ocp.fast_call import BufferedFunction

ON_LIMIT_TOL = 1e-9
LIMIT_EVENT_SLACK = 1e-12
"""An inactive limit's event function is a_j^T u - b_j + LIMIT_EVENT_SLACK (rad): a limit
just released sits on its boundary with a value that rounding may leave at -1e-17, where
a downward crossing of zero could never be seen, so a knee released by a constraint torque
that only touched zero (and then pushes again) would pass through its limit unnoticed
(a bent-contact optimum's stance knee went 0.05 rad past it); with the slack the crossing
is found 1e-12 rad inside, the limit is reached and holds again."""


class HybridModel(Protocol):
    n_q: int
    n_limits: int
    limit_names: tuple[str, ...]
    limit_rows: np.ndarray
    ode_limited: ca.Function
    heel_strike: ca.Function
    impact: ca.Function
    origin_shift: ca.Function
    limit_values: ca.Function
    limit_stop: ca.Function


@dataclass(frozen=True)
class Event:
    """One discrete event: ``kind`` is 'heel_strike', 'limit:<j>' or 'release:<j>'."""

    time: float
    kind: str
    x_minus: np.ndarray
    x_plus: np.ndarray


@dataclass(frozen=True)
class HybridTrajectory:
    """A simulated hybrid motion.

    ``times`` (N,) s and ``states`` (N, nx); an event's pre- and post-event states both
    appear at its time. ``origin`` (N,) is the slope-frame x of the current stance origin
    (m), so slope-frame positions are model positions + (origin, 0). ``stopped`` tells why
    the simulation ended: 'impacts' (requested number of heel strikes), 'time' or 'fall'.
    """

    times: np.ndarray
    states: np.ndarray
    origin: np.ndarray
    events: tuple[Event, ...]
    stopped: str
    sensitivity: np.ndarray | None = None
    """d(final state)/d(initial state) (nx, nx) when simulated with ``sensitivity``."""

    @property
    def heel_strikes(self) -> tuple[Event, ...]:
        return tuple(e for e in self.events if e.kind == "heel_strike")


class HybridEvents:
    """Event functions and reset maps of one model with controls ``p``, shared by both
    integrators; holds the current active set of joint limits. The functions evaluated
    at every integrator stage (right-hand side, guard, event rates, variational
    equation) go through :class:`ocp.fast_call.BufferedFunction` (bitwise the same
    values, about a 20th of the call overhead)."""

    def __init__(self, model: HybridModel, p: np.ndarray, limits: bool):
        self.model = model
        self.p = np.asarray(p, dtype=float)
        self.use_limits = limits and model.n_limits > 0
        self.active = np.zeros(model.n_limits)
        self.last_settle = (np.zeros(model.n_limits), np.zeros(model.n_limits))
        self._derivatives: ca.Function | None = None
        self._fast_derivatives: BufferedFunction | None = None
        self._rates: BufferedFunction | None = None
        self._ode = BufferedFunction(model.ode_limited)
        self._heel = BufferedFunction(model.heel_strike)

    def rhs(self, x: np.ndarray) -> np.ndarray:
        return self._ode(x, self.p, self.active)[0].ravel()

    def derivatives(self) -> ca.Function:
        """(x, active) -> (f, df/dx, dtau_v/dx) of the limited dynamics (built once)."""
        if self._derivatives is None:
            nx = 2 * self.model.n_q
            x, active = ca.MX.sym("x", nx), ca.MX.sym("active", self.model.n_limits)
            f, tau = self.model.ode_limited(x, self.p, active)
            self._derivatives = ca.Function("variational", [x, active],
                                            [f, ca.jacobian(f, x), ca.jacobian(tau, x)])
        return self._derivatives

    def rhs_variational(self, y: np.ndarray) -> np.ndarray:
        """The state and its flattened sensitivity Phi (nx, nx) side by side."""
        nx = 2 * self.model.n_q
        if self._fast_derivatives is None:
            self._fast_derivatives = BufferedFunction(self.derivatives())
        f, J, _ = self._fast_derivatives(y[:nx], self.active)
        phi = y[nx:].reshape(nx, nx)
        return np.concatenate([f.ravel(), (J @ phi).ravel()])

    def event_gradient(self, index: int, x: np.ndarray) -> np.ndarray:
        """Gradient in x of event function ``index`` (0 guard, 1+j limit j) under the
        current active set."""
        nx = 2 * self.model.n_q
        if index == 0:
            xs = ca.MX.sym("x", nx)
            return np.asarray(ca.Function("g", [xs], [ca.gradient(self.model.heel_strike(xs)[0], xs)])(x)).ravel()
        j = index - 1
        if self.active[j] > 0:
            return np.asarray(self.derivatives()(x, self.active)[2])[j]
        return np.concatenate([self.model.limit_rows[j], np.zeros(self.model.n_q)])

    def reset_jacobian(self, x: np.ndarray, impact: bool) -> np.ndarray:
        """Jacobian of the last reset (``impact`` then ``settle_limits``, or
        ``settle_limits`` alone) at its pre-event state ``x``, with the limit flags it used."""
        q, nx = self.model.n_q, 2 * self.model.n_q
        candidates, final = self.last_settle
        xs = ca.MX.sym("x", nx)
        y = self.model.impact(xs, self.p) if impact else xs
        if self.use_limits and candidates.any():
            y = self.model.limit_stop(y, candidates)
        if self.use_limits and final.any():
            A = ca.DM(self.model.limit_rows[final > 0])
            u = y[:q] - A.T @ ca.solve(A @ A.T, A @ y[:q])
            y = self.model.limit_stop(ca.vertcat(u, y[q:]), final)
        return np.asarray(ca.Function("reset", [xs], [ca.jacobian(y, xs)])(x))

    def guard(self, x: np.ndarray) -> tuple[float, float]:
        value, armed = self._heel(x)
        return float(value[0, 0]), float(armed[0, 0])

    def limit_values(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.model.limit_values(x)).ravel()

    def constraint_torques(self, x: np.ndarray) -> np.ndarray:
        return self._ode(x, self.p, self.active)[1].ravel()

    def event_value(self, x: np.ndarray, index: int) -> float:
        """Event function ``index`` of ``event_values`` alone (one CasADi call, not three)."""
        if index == 0:
            return float(self._heel(x)[0][0, 0])
        j = index - 1
        if self.active[j] > 0:
            return float(self._ode(x, self.p, self.active)[1][j, 0])
        return float(self.model.limit_rows[j] @ x[:self.model.n_q]) + LIMIT_EVENT_SLACK

    def event_rate(self, x: np.ndarray, index: int) -> float:
        """Time derivative of event function ``index`` along the flow under the current
        active set: d(guard)/dt, a_j^T qdot (inactive limit j) or d(tau_v,j)/dt (active).
        Its upward zero crossings are the local minima of the event function, where a
        shallow dip below zero lies that an integrator step can jump over."""
        if index > 0 and self.active[index - 1] == 0:
            return float(self.model.limit_rows[index - 1] @ x[self.model.n_q:])
        if self._rates is None:
            nx = 2 * self.model.n_q
            xs, active = ca.MX.sym("x", nx), ca.MX.sym("active", self.model.n_limits)
            f, tau = self.model.ode_limited(xs, self.p, active)
            guard = self.model.heel_strike(xs)[0]
            self._rates = BufferedFunction(
                ca.Function("rates", [xs, active], [ca.jtimes(guard, xs, f), ca.jtimes(tau, xs, f)]))
        guard_rate, tau_rate = self._rates(x, self.active)
        return float(guard_rate[0, 0]) if index == 0 else float(tau_rate[index - 1, 0])

    def event_values(self, x: np.ndarray) -> np.ndarray:
        """Guard value, then per limit: its value (inactive) or its tau_v (active)."""
        values = [self.guard(x)[0]]
        if self.use_limits:
            g = self.limit_values(x)
            tau = self.constraint_torques(x)
            values.extend(np.where(self.active > 0, tau, g + LIMIT_EVENT_SLACK))
        return np.array(values)

    def settle_limits(self, x: np.ndarray, released: int | None = None) -> np.ndarray:
        """Stop velocities into limits that are reached and activate those pushed into (4.6-4.7).

        ``released`` names a limit whose constraint torque just reached zero: it stays
        inactive even though it is still on its boundary.
        """
        if not self.use_limits:
            return x
        q = self.model.n_q
        g = self.limit_values(x)
        gdot = self.model.limit_rows @ x[q:]
        candidates = ((g <= ON_LIMIT_TOL) & (gdot <= ON_LIMIT_TOL)) | (self.active > 0)
        if released is not None:
            candidates[released] = False
        self.active = candidates.astype(float)
        if self.active.any():
            x = np.asarray(self.model.limit_stop(x, self.active)).ravel()
        while self.active.any():
            tau = self.constraint_torques(x)
            releasing = (self.active > 0) & (tau < 0)
            if not releasing.any():
                break
            self.active[np.argmin(np.where(self.active > 0, tau, np.inf))] = 0.0
        self.last_settle = (candidates.astype(float), self.active.copy())
        return self.project_on_limits(x)

    def project_on_limits(self, x: np.ndarray) -> np.ndarray:
        """Least-squares projection of the pose onto the active limit boundaries."""
        if not (self.use_limits and self.active.any()):
            return x
        q = self.model.n_q
        A = self.model.limit_rows[self.active > 0]
        g = self.limit_values(x)[self.active > 0]
        x = x.copy()
        x[:q] -= A.T @ np.linalg.solve(A @ A.T, g)
        return np.asarray(self.model.limit_stop(x, self.active)).ravel()

    def impact(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        x_plus = np.asarray(self.model.impact(x, self.p)).ravel()
        shift = float(self.model.origin_shift(x))
        self.active = np.zeros(self.model.n_limits)
        return self.settle_limits(x_plus), shift


class Recorder:
    """Collects the samples, events and stance-origin offsets of one simulation."""

    def __init__(self, t0: float, x0: np.ndarray):
        self.times, self.states, self.origin = [t0], [x0], [0.0]
        self.events: list[Event] = []
        self.offset = 0.0

    def extend(self, times: np.ndarray, states: np.ndarray) -> None:
        self.times.extend(times)
        self.states.extend(states)
        self.origin.extend([self.offset] * len(times))

    def event(self, t: float, kind: str, x_minus: np.ndarray, x_plus: np.ndarray, shift: float = 0.0) -> None:
        self.events.append(Event(t, kind, x_minus.copy(), x_plus.copy()))
        if not np.array_equal(self.states[-1], x_minus) or self.times[-1] != t:
            self.extend([t], [x_minus])
        self.offset += shift
        self.extend([t], [x_plus])

    def result(self, stopped: str, sensitivity: np.ndarray | None = None) -> HybridTrajectory:
        return HybridTrajectory(
            np.asarray(self.times), np.asarray(self.states), np.asarray(self.origin), tuple(self.events), stopped,
            sensitivity,
        )


def handle_event(hybrid: HybridEvents, rec: Recorder, index: int, t: float, x: np.ndarray) -> tuple[np.ndarray, bool]:
    """Apply the event with ``index`` (0 = guard, 1+j = limit j); returns (x, was_heel_strike)."""
    if index == 0:
        x_plus, shift = hybrid.impact(x)
        rec.event(t, "heel_strike", x, x_plus, shift)
        return x_plus, True
    j = index - 1
    reaching = hybrid.active[j] == 0
    hybrid.active[j] = 1.0 if reaching else 0.0
    x_plus = hybrid.settle_limits(x, released=None if reaching else j)
    name = hybrid.model.limit_names[j]
    rec.event(t, ("limit:" if reaching else "release:") + name, x, x_plus)
    return x_plus, False
