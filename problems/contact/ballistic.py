"""Make a pose sequence exactly consistent with Newton for the whole body: a centre-of-mass
path that is ballistic in flight and twice continuously differentiable, so that its ground
reaction is known exactly (the truth of the clips built by ``problems.contact.synthetic_running``
and ``problems.contact.synthetic_flight``).

For any motion of any body the total external force is m (a_com - g) (gravity vector g,
m/s^2). With the ground the only other external force, the ground reaction is

    F(t) = m (a_com(t) - g),

zero exactly where the body is in flight, and it must push (F . n >= 0). Recorded or
retargeted clips do not obey this (a DeepMimic run's centre of mass accelerates in
"flight"). This module replaces the centre of mass's path, keeping the joint motion and the
root orientation: given the stance intervals [t_land, t_off] (times at which the body
touches and leaves the ground),

* flight: the parabola c(t) = c_a + v_a (t - t_a) + g (t - t_a)^2 / 2 through the original
  centre of mass at the flight's two ends (take-off, landing, or the clip's first/last
  time);
* stance: the quintic in t that meets the two neighbouring parabolas in position,
  velocity and acceleration (= g) at both ends, so F is continuous and zero at touch-down
  and take-off, and the path is C2 over the whole clip (a stance at the start or end of
  the clip starts or ends at the clip's own centre-of-mass state there).

The root translation is shifted by the difference of the new and the old centre of mass
(a translation of every segment moves the centre of mass by the same vector). The new path
is piecewise polynomial, so F, its impulse and the flight parabolas are exact: the second
central difference of a parabola is exact, and so is the clip's impulse-momentum balance
integral_0^T F dt = m (v(T) - v(0)) - m g T (checked by ``check``).

Only the translation is made consistent. The root orientation keeps the clip's, so the
angular momentum about the centre of mass is not conserved in flight: no contact can
supply that torque residual (it does not enter the vertical forces scored).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynamics.body3d import Body3D


def centre_of_mass(body: Body3D, q: np.ndarray) -> np.ndarray:
    """(T, 3) whole-body centre of mass (m, world) of the poses q (T, n_q)."""
    n = len(q)
    positions = np.asarray(body.segment_frames.map(n)(np.asarray(q, float).T)[0])  # 3 x (S n)
    masses = np.array([s.mass.mass for s in body.skeleton.segments])
    positions = positions.reshape(3, len(masses), n, order="F")
    return (np.einsum("isn,s->ni", positions, masses) / masses.sum())


@dataclass(frozen=True)
class Path:
    """A piecewise polynomial path: piece k holds on [knots[k], knots[k+1]] with
    c(t) = sum_j coefficients[k, j] (t - knots[k])^j (coefficients (K, 6, 3), m, s);
    ``stance[k]``: piece k is a stance (quintic) or a flight (parabola)."""

    knots: np.ndarray
    coefficients: np.ndarray
    stance: np.ndarray

    def _piece(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.stance) - 1)

    def derivative(self, t, order: int = 0) -> np.ndarray:
        """(len(t), 3) position (order 0, m), velocity (1, m/s) or acceleration (2, m/s^2)."""
        t = np.atleast_1d(np.asarray(t, float))
        k = self._piece(t)
        tau = t - self.knots[k]
        powers = np.arange(6)
        factor = np.ones(6)
        for i in range(order):
            factor = factor * np.maximum(powers - i, 0)
        exponents = np.maximum(powers - order, 0)
        basis = factor * tau[:, None] ** exponents
        return np.einsum("tj,tji->ti", basis, self.coefficients[k])

    def in_stance(self, t) -> np.ndarray:
        """(len(t),) bool: t lies in a stance piece (a piece holds from its knot up to the
        next; the clip's last time belongs to the last piece). At a touch-down knot the
        stance quintic's acceleration is g, so F = 0 there all the same."""
        return self.stance[self._piece(np.atleast_1d(np.asarray(t, float)))]


def _quintic(duration: float, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """(6, 3) coefficients in tau in [0, duration] meeting ``start`` and ``end`` (3, 3): rows
    position, velocity, acceleration at tau = 0 and tau = duration."""
    rows = []
    for tau in (0.0, duration):
        for order in range(3):
            row = np.zeros(6)
            for j in range(order, 6):
                row[j] = np.prod(np.arange(j - order + 1, j + 1)) * tau ** (j - order)
            rows.append(row)
    rhs = np.vstack([start, end])
    return np.linalg.solve(np.array(rows), rhs)


def newtonian_path(t: np.ndarray, com: np.ndarray, stances: list[tuple[float, float]],
                   gravity: np.ndarray) -> Path:
    """The C2 path of the module docstring over [t[0], t[-1]]: ``com`` (T, 3) the original
    centre of mass at the frame times ``t`` (interpolated linearly between frames),
    ``stances`` the sorted, disjoint (touch-down, take-off) times; ``gravity`` (3,) m/s^2.
    A stance may begin at t[0] or end at t[-1] (the clip starts or ends in contact): its
    quintic then starts (ends) at the original centre of mass's position, velocity and
    acceleration there (central differences of ``com``)."""
    g = np.asarray(gravity, float)
    t = np.asarray(t, float)
    t0, t1 = float(t[0]), float(t[-1])
    velocity = np.gradient(com, t, axis=0)
    acceleration = np.gradient(velocity, t, axis=0)
    state = lambda time, data: np.array([np.interp(time, t, data[:, i]) for i in range(3)])  # noqa: E731
    pieces = []  # (start, end, is stance)
    last = t0
    for land, off in stances:
        if not (last <= land < off <= t1) or (land == last and pieces and pieces[-1][2]):
            raise ValueError(f"stance ({land}, {off}) must lie inside the clip, after the previous one")
        if land > last:
            pieces.append((last, land, False))
        pieces.append((land, off, True))
        last = off
    if last < t1:
        pieces.append((last, t1, False))
    flights = {}
    for a, b, is_stance in pieces:
        if not is_stance:
            ca, cb = state(a, com), state(b, com)
            flights[a] = (ca, (cb - ca) / (b - a) - 0.5 * g * (b - a))
    knots, coefficients = [], []
    for i, (a, b, is_stance) in enumerate(pieces):
        coefficient = np.zeros((6, 3))
        if not is_stance:
            coefficient[0], coefficient[1], coefficient[2] = *flights[a], 0.5 * g
        else:
            if i > 0:
                start_a = pieces[i - 1][0]
                ca, va = flights[start_a]
                duration = a - start_a
                start = np.vstack([ca + va * duration + 0.5 * g * duration ** 2, va + g * duration, g])
            else:
                start = np.vstack([state(a, com), state(a, velocity), state(a, acceleration)])
            if i + 1 < len(pieces):
                end = np.vstack([*flights[b], g])
            else:
                end = np.vstack([state(b, com), state(b, velocity), state(b, acceleration)])
            coefficient = _quintic(b - a, start, end)
        knots.append(a)
        coefficients.append(coefficient)
    knots.append(t1)
    return Path(np.array(knots), np.array(coefficients), np.array([p[2] for p in pieces]))


def stance_intervals(contact: np.ndarray, t: np.ndarray) -> list[tuple[float, float]]:
    """(touch-down, take-off) times of the runs of consecutive contact frames (bool (T,)):
    half a frame before the first and after the last contact frame of each run, or the
    clip's first (last) time for a run that starts (ends) the clip."""
    contact = np.asarray(contact, bool)
    t = np.asarray(t, float)
    dt = float(t[1] - t[0])
    padded = np.concatenate([[False], contact, [False]]).astype(int)
    starts = np.flatnonzero(np.diff(padded) == 1)
    ends = np.flatnonzero(np.diff(padded) == -1) - 1
    return [(float(t[0]) if i == 0 else float(t[i] - 0.5 * dt), float(t[-1]) if j == len(t) - 1 else float(t[j] + 0.5 * dt))
            for i, j in zip(starts, ends)]


def make_newtonian(body: Body3D, q: np.ndarray, t: np.ndarray, stances: list[tuple[float, float]],
                   gravity: np.ndarray) -> tuple[np.ndarray, Path]:
    """Poses with the root translation shifted onto the path of ``newtonian_path``, and that path."""
    com = centre_of_mass(body, q)
    path = newtonian_path(t, com, stances, gravity)
    out = np.array(q, float)
    out[:, :3] += path.derivative(t) - com
    return out, path


def ground_reaction(path: Path, t: np.ndarray, mass: float, gravity: np.ndarray) -> np.ndarray:
    """(T, 3) N: m (a_com - g) at the times t, exactly zero in flight."""
    force = mass * (path.derivative(t, 2) - np.asarray(gravity, float))
    force[~path.in_stance(t)] = 0.0  # exactly, not to round-off
    return force


def impulse_error(path: Path, mass: float, gravity: np.ndarray) -> float:
    """|integral of m (a_com - g) over the clip - (m (v(T) - v(0)) - m g T)| (N s), the
    integral by 6-point Gauss-Legendre quadrature of every piece (exact for these
    polynomials): zero to round-off when the pieces join with continuous velocity."""
    g = np.asarray(gravity, float)
    nodes, weights = np.polynomial.legendre.leggauss(6)
    total = np.zeros(3)
    for a, b in zip(path.knots[:-1], path.knots[1:]):
        times = 0.5 * (b - a) * nodes + 0.5 * (a + b)
        # evaluate inside the piece (the right end belongs to the next piece otherwise)
        force = mass * (path.derivative(np.clip(times, a, np.nextafter(b, a)), 2) - g)
        total += 0.5 * (b - a) * weights @ force
    t0, t1 = path.knots[0], path.knots[-1]
    momentum = mass * (path.derivative(np.nextafter(t1, t0), 1)[0] - path.derivative(t0, 1)[0]) - mass * g * (t1 - t0)
    return float(np.linalg.norm(total - momentum))
