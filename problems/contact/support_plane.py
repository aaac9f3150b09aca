"""The plane of the resting support points: a geometric estimate of the ground's tilt that
does not depend on the contact law.

Why. The law's fit (``problems.contact.fit``) sees the plane only through the forces the
law gives the points near it. A resting foot is nearly still, so the law's force on it is
nearly constant and cannot follow the large, changing push of a jump's crouch and
landing; on a flight-heavy jump built on an 8 deg slope (``problems.contact.synthetic_flight``,
12 contact frames each side of a 29-frame flight) the fit tilts the plane 13.9 deg off the
truth (Laplace tilt std 14 deg) and the fall-back on ``up`` leaves it 8 deg off. Yet the
points that carry the body are on the ground and at rest, and they span the two feet.

What. Over the frames where the motion needs a push of at least ``SUPPORT_FORCE`` m g
along the current normal (root force without contact), the support points are the contact
points moving slower than ``REST_SPEED`` within ``BAND_M`` of the lowest of them along the
current normal; the plane is their total-least-squares fit (smallest principal axis of
their scatter), and the selection is repeated with the new normal (starting from ``up``)
until it settles. Its tilt standard deviation counts each frame as one observation (the
points of one frame, and of one resting foot over consecutive frames, are not independent):
std = RMS residual / sqrt(scatter along the weakest in-plane axis per point x frames).
The plane is determined when at least ``MIN_FRAMES`` frames carry support points, they
span both in-plane directions by more than ``MIN_SPAN_M`` (not a line), and the std is
below ``problems.contact.uncertainty.TILT_STD_MAX_DEG``.

How it is used (``problems.contact.uncertainty.estimate_with_uncertainty``): when the
law's fit leaves the tilt undetermined, the prior on the tilt is centred on this plane
(standard deviation the larger of its std and ``PRIOR_FLOOR_DEG``) instead of the file's
``up`` if it is determined and tilted beyond its systematic error
(``uncertainty.SUPPORT_SYSTEMATIC_DEG``); otherwise the estimate falls back on ``up``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import ContactData

SUPPORT_FORCE = 0.25
"""Fraction of body weight the needed normal force must exceed for a frame to be a support frame."""
REST_SPEED = 0.25
"""m/s: support points move slower than this (in the fitted walks resting feet move
< 0.1 m/s, swinging feet near the ground 0.7-3.4 m/s: ``problems.contact.distribution``)."""
BAND_M = 0.02
"""m: support points lie within this of the lowest resting point of their frame."""
MIN_FRAMES = 5
MIN_SPAN_M = 0.03
"""m: the support points' RMS spread along the weakest in-plane axis must exceed this."""
PRIOR_FLOOR_DEG = 1.0
"""deg: the prior on the support plane is never narrower than this, the size of its
systematic error on level clips (1.3-2.3 deg, ``uncertainty.SUPPORT_SYSTEMATIC_DEG``)."""
ROUNDS = 10


@dataclass(frozen=True)
class SupportPlane:
    """The fitted plane (unit ``normal``, ``offset`` m), its tilt std (deg), the number of
    support frames and points, the RMS spread along the weakest in-plane axis (m), the RMS
    residual (m), and whether it determines the ground (module docstring)."""

    normal: np.ndarray
    offset: float
    tilt_std_deg: float
    frames: int
    points: int
    span_m: float
    rms_m: float
    determined: bool

    def as_dict(self) -> dict:
        number = lambda x: float(x) if math.isfinite(x) else None  # noqa: E731
        return {"normal": self.normal.tolist(), "offset_m": self.offset, "tilt_std_deg": number(self.tilt_std_deg),
                "frames": self.frames, "points": self.points, "span_m": self.span_m, "rms_m": self.rms_m,
                "determined": self.determined}


def _select(data: ContactData, normal: np.ndarray) -> np.ndarray:
    """(T, Nc) bool: the support points for the current ``normal``."""
    needed = data.root0[:, :3] @ normal
    pushing = needed >= SUPPORT_FORCE * data.mass * STANDARD_GRAVITY
    resting = np.linalg.norm(data.velocities, axis=2) < REST_SPEED
    heights = np.where(resting, data.points @ normal, np.inf)
    lowest = heights.min(axis=1, keepdims=True)
    return pushing[:, None] & resting & (heights <= lowest + BAND_M)


def support_plane(data: ContactData, tilt_std_max_deg: float = 1.0) -> SupportPlane:
    """The plane of the resting support points of ``data`` (module docstring)."""
    up = np.asarray(data.up, float) / np.linalg.norm(data.up)
    normal = up.copy()
    chosen = np.zeros(data.points.shape[:2], bool)
    for _ in range(ROUNDS):
        chosen_new = _select(data, normal)
        if chosen_new.sum() < 3:
            return SupportPlane(up, math.nan, math.inf, int(chosen_new.any(axis=1).sum()), int(chosen_new.sum()),
                                0.0, math.nan, False)
        points = data.points[chosen_new]
        centre = points.mean(axis=0)
        _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
        fitted = vt[2] if vt[2] @ up > 0 else -vt[2]
        settled = np.array_equal(chosen_new, chosen) and np.allclose(fitted, normal, atol=1e-12)
        normal, chosen = fitted, chosen_new
        if settled:
            break
    points = data.points[chosen]
    centre = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centre, full_matrices=False)
    n_points, frames = len(points), int(chosen.any(axis=1).sum())
    residual = (points - centre) @ normal
    rms = float(np.sqrt(np.mean(residual ** 2)))
    span = float(s[1] / math.sqrt(n_points))  # RMS spread along the weakest in-plane axis
    # each frame one observation: scatter per point times the number of frames
    std = rms / (span * math.sqrt(frames)) if span > 0 else math.inf
    std_deg = math.degrees(std)
    determined = frames >= MIN_FRAMES and span > MIN_SPAN_M and std_deg <= tilt_std_max_deg
    return SupportPlane(normal, float(normal @ centre), std_deg, frames, n_points, span, rms, determined)
