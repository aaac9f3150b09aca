"""Collocation methods as typed objects: defects + quadrature + interpolation.

A phase of duration T is split into N equal intervals of length h = T / N. A method
decides where the state and the algebraic inputs live (its collocation points), how the
dynamics xdot = f(x, w) become algebraic defects, how a running cost is integrated, and
how a solution is interpolated between points consistently with the method. Points are
stored in time order: for Hermite-Simpson that is node, midpoint, node, ...

Every method can be swapped on the same problem (tests solve one small problem with
each and re-simulate the result).

Orders (local error per interval ~ h^(order + 1)): trapezoidal 2, Hermite-Simpson 4,
Radau (Legendre-Gauss-Radau collocation, IIA) of degree d: 2d - 1 at the nodes. The
higher orders matter for unstable dynamics, where a local error grows through the step:
on the Kneed Walker's ``free`` gait (5 km/h, 0.7 m) the flow amplifies a node error about
650 times over one step, so Hermite-Simpson's 4.6e-6 local error becomes 9e-3.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Protocol

import casadi as ca
import numpy as np


class Transcription(Protocol):
    name: str
    points_per_interval: int

    def n_points(self, intervals: int) -> int: ...
    def point_times(self, intervals: int) -> np.ndarray: ...
    def defects(self, X: ca.MX, F: ca.MX, h: ca.MX) -> ca.MX: ...
    def quadrature(self, L: ca.MX, h: ca.MX) -> ca.MX: ...
    def interpolate(self, times: np.ndarray, X: np.ndarray, F: np.ndarray, t: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Trapezoidal:
    """Trapezoidal collocation: x_{k+1} - x_k = h/2 (f_k + f_{k+1}); second order.

    The state between nodes is the quadratic whose derivative is linear between f_k and
    f_{k+1}, which is what the defect integrates.
    """

    name: str = "trapezoidal"
    points_per_interval: int = 1

    def n_points(self, intervals: int) -> int:
        return intervals + 1

    def point_times(self, intervals: int) -> np.ndarray:
        """Times of the points as fractions of the phase duration."""
        return np.linspace(0.0, 1.0, intervals + 1)

    def defects(self, X, F, h):
        """X, F: (n_points, nx) states and state derivatives; returns (N, nx) defects."""
        return X[1:, :] - X[:-1, :] - 0.5 * h * (F[:-1, :] + F[1:, :])

    def quadrature(self, L, h):
        """Integral of the running cost sampled at the points, L: (n_points, 1)."""
        return 0.5 * h * (ca.sum1(L[:-1, :]) + ca.sum1(L[1:, :]))

    def interpolate(self, times, X, F, t):
        k = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
        h = times[k + 1] - times[k]
        tau = (t - times[k])[:, None]
        return X[k] + F[k] * tau + (F[k + 1] - F[k]) * tau**2 / (2 * h[:, None])


@dataclass(frozen=True)
class HermiteSimpson:
    """Separated Hermite-Simpson collocation; fourth order.

    With midpoint states x_m as variables:
      x_m = (x_k + x_{k+1}) / 2 + h/8 (f_k - f_{k+1}),
      x_{k+1} - x_k = h/6 (f_k + 4 f_m + f_{k+1}).
    The running cost uses Simpson's rule; interpolation is the cubic Hermite spline
    through the nodes with their derivatives.
    """

    name: str = "hermite-simpson"
    points_per_interval: int = 2

    def n_points(self, intervals: int) -> int:
        return 2 * intervals + 1

    def point_times(self, intervals: int) -> np.ndarray:
        return np.linspace(0.0, 1.0, 2 * intervals + 1)

    def defects(self, X, F, h):
        xk, xm, xn = X[0:-1:2, :], X[1::2, :], X[2::2, :]
        fk, fm, fn = F[0:-1:2, :], F[1::2, :], F[2::2, :]
        interpolation = xm - 0.5 * (xk + xn) - h / 8 * (fk - fn)
        simpson = xn - xk - h / 6 * (fk + 4 * fm + fn)
        return ca.vertcat(interpolation, simpson)

    def quadrature(self, L, h):
        return h / 6 * (ca.sum1(L[0:-1:2, :]) + 4 * ca.sum1(L[1::2, :]) + ca.sum1(L[2::2, :]))

    def interpolate(self, times, X, F, t):
        nodes, Xn, Fn = times[::2], X[::2], F[::2]
        k = np.clip(np.searchsorted(nodes, t, side="right") - 1, 0, len(nodes) - 2)
        h = (nodes[k + 1] - nodes[k])[:, None]
        s = (t[:, None] - nodes[k][:, None]) / h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * Xn[k] + h10 * h * Fn[k] + h01 * Xn[k + 1] + h11 * h * Fn[k + 1]


@dataclass(frozen=True)
class Radau:
    """Legendre-Gauss-Radau (Radau IIA) collocation of ``degree`` d; order 2d - 1.

    Each interval holds its start node and the d Radau points tau_1 < ... < tau_d = 1
    (the last is the next node), so a phase of N intervals has d N + 1 points. The state
    is the degree-d polynomial through the d + 1 points; the defects make its derivative
    equal h f at the d collocation points: sum_r D[j, r] x_r = h f_j, j = 1..d, with
    D[j, r] = l_r'(tau_j) of the Lagrange basis. The running cost uses the Radau
    quadrature weights (exact for polynomials of degree 2d - 2) at tau_1..tau_d; the
    derivative at the phase's first point enters no defect (its algebraic inputs are
    still fixed by the equations of motion imposed at every point).
    """

    degree: int = 3

    @property
    def name(self) -> str:
        return f"radau{self.degree}"

    @property
    def points_per_interval(self) -> int:
        return self.degree

    def _tau(self) -> np.ndarray:
        return np.concatenate([[0.0], np.asarray(ca.collocation_points(self.degree, "radau"), dtype=float)])

    def _basis(self) -> tuple[np.ndarray, np.ndarray]:
        """(D (d, d+1): basis derivatives at tau_1..tau_d, b (d,): quadrature weights)."""
        tau = self._tau()
        d = self.degree
        D, b = np.zeros((d, d + 1)), np.zeros(d)
        for r in range(d + 1):
            others = np.delete(tau, r)
            poly = np.poly1d(others, r=True) / np.prod(tau[r] - others)
            D[:, r] = np.polyder(poly)(tau[1:])
            if r:
                b[r - 1] = np.polyint(poly)(1.0)
        return D, b

    def n_points(self, intervals: int) -> int:
        return self.degree * intervals + 1

    def point_times(self, intervals: int) -> np.ndarray:
        tau = self._tau()[1:]
        return np.concatenate([[0.0], (np.arange(intervals)[:, None] + tau[None, :]).ravel() / intervals])

    def defects(self, X, F, h):
        d = self.degree
        N = (X.shape[0] - 1) // d
        D, _ = self._basis()
        rows = [X[r:r + d * (N - 1) + 1:d, :] for r in range(d + 1)]
        out = []
        for j in range(1, d + 1):
            slope = sum(float(D[j - 1, r]) * rows[r] for r in range(d + 1))
            out.append(slope - h * F[j:j + d * (N - 1) + 1:d, :])
        return ca.vertcat(*out)

    def quadrature(self, L, h):
        d = self.degree
        _, b = self._basis()
        N = (L.shape[0] - 1) // d
        return h * sum(float(b[j - 1]) * ca.sum1(L[j:j + d * (N - 1) + 1:d, :]) for j in range(1, d + 1))

    def interpolate(self, times, X, F, t):
        d = self.degree
        N = (len(times) - 1) // d
        nodes = times[::d]
        k = np.clip(np.searchsorted(nodes, t, side="right") - 1, 0, N - 1)
        tau_all = times[(k * d)[:, None] + np.arange(d + 1)[None, :]]
        out = np.zeros((len(t), X.shape[1]))
        for r in range(d + 1):
            weight = np.ones(len(t))
            for m in range(d + 1):
                if m != r:
                    weight *= (t - tau_all[:, m]) / (tau_all[:, r] - tau_all[:, m])
            out += weight[:, None] * X[k * d + r]
        return out


METHODS: Mapping[str, Transcription] = MappingProxyType(
    {m.name: m for m in (Trapezoidal(), HermiteSimpson(), Radau(3), Radau(5))})


def method_from_name(name: str) -> Transcription:
    """The method called ``name``; raises ValueError listing the known ones."""
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; choose from {sorted(METHODS)}") from None
