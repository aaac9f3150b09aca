"""The 3D kinematic DOFs conditioned on the walker: thesis (3.17) with Table 3.1.

Each DOF psi_j not fixed by the walker follows a damped second-order Markov process

    psi_t = psi_{t-1} + dt alpha_j psidot_{t-1} + dt^2 (k_j (psibar_j - psi_{t-1}) + eta_j),
    psidot_{t-1} = (psi_{t-1} - psi_{t-2}) / dt,   eta_j ~ N(0, sigma_j^2) truncated so that
    psi_min_j <= psi_t <= psi_max_j,

dt = 1/fps (s), sigma in rad/s^2, k in 1/s^2, alpha dimensionless, angles in rad.

Table 3.1 as extracted (columns alpha*, k, psibar, sigma, (psi_min, psi_max)); what the
PDF extraction garbled and how it is read here:

| DOF (axis)          | alpha | k  | psibar      | sigma | limits         |
|---------------------|-------|----|-------------|-------|----------------|
| torso side          | 0.9   | 5  | 0           | 25    | (-inf, inf)    |
| torso front         | 0.9   | 5  | 0           | 25    | (-inf, inf)    |
| torso up            | 0.75  | 0  | 0           | 300   | (-inf, inf)    |
| hip front (each)    | 0.5   | 5  | 0           | 50    | (-pi/8, pi/8)  |
| hip up (each)       | 0.5   | 5  | 0           | 50    | (-pi/8, pi/8)  |
| stance knee side    | 0.75  | 20 | 0           | 50    | (0, pi)        |
| swing knee side     | 0.9   | 15 | 5 psi_hip   | 300   | (0, pi)        |
| ankle side (each)   | 0.9   | 50 | 0           | 50    | (-pi/8, pi/8)  |
| ankle front (each)  | 0.9   | 50 | 0           | 50    | (-pi/8, pi/8)  |

* The limits "(−π\\n8 , π\\n8 )" are the fraction pi/8 split over two lines: (-pi/8, pi/8)
  (22.5 degrees).
* "Side", "Front", "Up" name the rotation axis: side = the lateral axis (flexion, pitch),
  front = the forward axis (abduction, roll), up = the vertical (yaw, internal rotation).
  The hip's side rotation ("Hip X") is not listed: it equals the walker's leg angle.
* (3.17) prints one unmatched parenthesis, "dt^2(k(psibar - psi)) + eta)": eta is read as
  inside the dt^2 factor (its units, rad/s^2 per the text, require it).
* alpha* is given for dt = 1/30 s with square roots at 1/60 s; for any dt this module uses
  alpha(dt) = alpha_30 ** (30 dt), which is both.
* Swing-knee rest (**): psibar = 5 psi_hip, psi_hip the sagittal angle between the legs,
  here stance-leg angle minus swing-leg angle (positive just after heel strike, when the
  swing leg trails, negative at the end of the step), as the text describes.
* The stance and swing knee rows apply to whichever leg has that role; the knee angles
  themselves belong to the physical legs and stay continuous through heel strike.
* Knee flexion is positive (0 = straight); torso up is the heading of the walker's plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np
from scipy.special import ndtr, ndtri


@dataclass(frozen=True)
class DofParams:
    """One row of Table 3.1: ``alpha`` at dt = 1/30 s, ``k`` (1/s^2), ``rest`` (rad),
    ``sigma`` (rad/s^2), limits (rad)."""

    alpha: float
    k: float
    rest: float
    sigma: float
    lower: float = -math.inf
    upper: float = math.inf

    def alpha_at(self, dt: float) -> float:
        """alpha for a frame of dt s: alpha_30 ** (30 dt) (the square root at 60 Hz)."""
        return self.alpha ** (30.0 * dt)


EIGHTH = math.pi / 8
TORSO_SIDE = DofParams(0.9, 5.0, 0.0, 25.0)
TORSO_FRONT = DofParams(0.9, 5.0, 0.0, 25.0)
TORSO_UP = DofParams(0.75, 0.0, 0.0, 300.0)
HIP_FRONT = DofParams(0.5, 5.0, 0.0, 50.0, -EIGHTH, EIGHTH)
HIP_UP = DofParams(0.5, 5.0, 0.0, 50.0, -EIGHTH, EIGHTH)
STANCE_KNEE = DofParams(0.75, 20.0, 0.0, 50.0, 0.0, math.pi)
SWING_KNEE = DofParams(0.9, 15.0, math.nan, 300.0, 0.0, math.pi)  # rest = 5 psi_hip
SWING_KNEE_REST_GAIN = 5.0
ANKLE_SIDE = DofParams(0.9, 50.0, 0.0, 50.0, -EIGHTH, EIGHTH)
ANKLE_FRONT = DofParams(0.9, 50.0, 0.0, 50.0, -EIGHTH, EIGHTH)

TABLE_3_1: Mapping[str, DofParams] = MappingProxyType({
    "torso_side": TORSO_SIDE, "torso_front": TORSO_FRONT, "torso_up": TORSO_UP,
    "hip_front": HIP_FRONT, "hip_up": HIP_UP, "stance_knee": STANCE_KNEE, "swing_knee": SWING_KNEE,
    "ankle_side": ANKLE_SIDE, "ankle_front": ANKLE_FRONT,
})
"""Table 3.1 by row name."""


def truncated_normal(lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Standard normal samples truncated to [lower, upper] (broadcast arrays, lower <= upper),
    by inversion; intervals above the mean are mirrored below it so the tail stays accurate."""
    lower, upper = np.broadcast_arrays(np.asarray(lower, float), np.asarray(upper, float))
    flip = lower > 0
    a = np.where(flip, -upper, lower)
    b = np.where(flip, -lower, upper)
    pa, pb = ndtr(a), ndtr(b)
    u = pa + rng.random(a.shape) * (pb - pa)
    z = np.clip(ndtri(np.clip(u, 1e-300, 1.0 - 1e-16)), a, b)
    return np.where(flip, -z, z)


def second_order_step(psi: np.ndarray, psi_prev: np.ndarray, dt: float, alpha: np.ndarray, k: np.ndarray,
                      rest: np.ndarray, sigma: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                      rng: np.random.Generator) -> np.ndarray:
    """psi_t of (3.17) from psi_{t-1} = ``psi`` and psi_{t-2} = ``psi_prev`` (arrays (N, D));
    parameters broadcast against them. The acceleration noise is truncated so the result
    lies in [lower, upper]; with sigma = 0 the deterministic part is clipped to the limits."""
    velocity = (psi - psi_prev) / dt
    base = psi + dt * alpha * velocity + dt * dt * k * (rest - psi)
    sigma = np.broadcast_to(np.asarray(sigma, float), base.shape)
    scale = dt * dt * np.where(sigma > 0, sigma, 1.0)
    z = truncated_normal((lower - base) / scale, (upper - base) / scale, rng)
    step = base + np.where(sigma > 0, scale * z, 0.0)
    return np.clip(step, lower, upper)


@dataclass(frozen=True)
class DofSet:
    """Named DOFs with their Table 3.1 rows: ``names`` (D,), ``rows`` (D,) of DofParams.
    Rows whose ``rest`` is NaN get their rest per particle from the caller."""

    names: tuple[str, ...]
    rows: tuple[DofParams, ...]

    def arrays(self, dt: float) -> dict[str, np.ndarray]:
        """(D,) arrays alpha (at dt), k, rest, sigma, lower, upper."""
        return {
            "alpha": np.array([r.alpha_at(dt) for r in self.rows]), "k": np.array([r.k for r in self.rows]),
            "rest": np.array([r.rest for r in self.rows]), "sigma": np.array([r.sigma for r in self.rows]),
            "lower": np.array([r.lower for r in self.rows]), "upper": np.array([r.upper for r in self.rows]),
        }
