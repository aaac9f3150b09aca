"""Froude (dynamic) similarity: the walkers and their gait tables for a person of any size.

The committed gait tables and the thesis's prior constants are for walkers of leg length
1 m (g = 9.81 m/s^2, masses per unit body mass). Scaling every length by L (m), inertias
(per unit mass) by L^2 and keeping g gives a walker whose motions are those of the unit
walker with time stretched by sqrt(L): angles are unchanged, angular rates scale by
1/sqrt(L), speeds by sqrt(L), and the controls by their dimensions (per unit mass):
stiffness (m^2/s^2 per rad) by L, damping (m^2/s per rad) by L^1.5, impulse (m/s) by
sqrt(L), torque (m^2/s^2) by L. The priors keep their statistics in unit-walker units
and convert with these factors; ``tests/track/test_track_priors_walker.py`` checks the
scaled gait against the unit one.

Leg length from stature: L = 0.53 H (hip height, as ``body_pose.BodyDimensions``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from dynamics.walkers import AnthropomorphicParams, KneedParams

LEG_FRACTION_OF_HEIGHT = 0.53


@dataclass(frozen=True)
class Froude:
    """Conversion factors SI(walker of leg length ``leg``) = factor * unit-walker value."""

    leg: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.leg) and self.leg > 0):
            raise ValueError(f"leg length must be a positive number of metres, got {self.leg}")

    @property
    def length(self) -> float:
        return self.leg

    @property
    def time(self) -> float:
        return math.sqrt(self.leg)

    @property
    def rate(self) -> float:
        """Angular velocity."""
        return 1.0 / math.sqrt(self.leg)

    @property
    def speed(self) -> float:
        return math.sqrt(self.leg)

    @property
    def stiffness(self) -> float:
        return self.leg

    @property
    def damping(self) -> float:
        return self.leg ** 1.5

    @property
    def impulse(self) -> float:
        return math.sqrt(self.leg)

    @property
    def torque(self) -> float:
        return self.leg


def leg_length(height_m: float) -> float:
    """Hip height (m) of a person of stature ``height_m`` (m)."""
    if not (math.isfinite(height_m) and height_m > 0):
        raise ValueError(f"height must be a positive number of metres, got {height_m}")
    return LEG_FRACTION_OF_HEIGHT * height_m


def scaled_anthropomorphic(leg: float, base: AnthropomorphicParams = AnthropomorphicParams()) -> AnthropomorphicParams:
    """``base`` (a unit-leg walker) with lengths x leg and inertias x leg^2."""
    return dataclasses.replace(base, leg_length=base.leg_length * leg, leg_com=base.leg_com * leg,
                               foot_radius=base.foot_radius * leg, torso_inertia=base.torso_inertia * leg ** 2,
                               leg_inertia=base.leg_inertia * leg ** 2)


def scaled_kneed(leg: float, base: KneedParams = KneedParams()) -> KneedParams:
    """``base`` (a unit-leg walker) with lengths x leg and inertias x leg^2 (angles kept)."""
    lengths = ("torso_com", "thigh_length", "thigh_com", "shank_length", "shank_com", "shank_com_offset", "foot_radius")
    inertias = ("torso_inertia", "thigh_inertia", "shank_inertia")
    return dataclasses.replace(base, **{f: getattr(base, f) * leg for f in lengths},
                               **{f: getattr(base, f) * leg ** 2 for f in inertias})
