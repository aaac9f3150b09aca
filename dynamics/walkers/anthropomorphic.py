"""Kuo's Anthropomorphic Walker (thesis §3.3, SPEC §2).

Two straight legs of length L with circular feet of radius R that roll without slip, a
torso (point-like mass mt with inertia It at the hip) rigidly attached to the stance leg,
a torsional hip spring kappa and an impulsive toe-off iota along the stance leg just
before heel strike.

State x = (phi1, phi2, dphi1, dphi2): global angles of the stance and swing legs,
counter-clockwise from the slope normal (a leg leaning forward, top ahead of its foot,
has a negative angle). Controls p = (kappa, iota): hip stiffness (N m/rad per unit mass)
and toe-off impulse (N s per unit mass).

The impact map uses three parts with fixed identities (leg A, leg B, torso) so that the
torso's move to the new stance leg is part of the momentum balance: with iota = 0 the
whole system's angular momentum about the new contact point is conserved, for point
feet and for round feet alike (the only external impulse acts at that point).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics import planar
from dynamics.gravity import STANDARD_GRAVITY
from dynamics.planar import PlanarPart, PlanarPose
from dynamics.walkers.base import JointTorque, PlanarWalker, WalkerDescription
from dynamics.walkers.geometry import down, gravity_vector, up
from dynamics.walkers.params import check_parameters


@dataclass(frozen=True)
class AnthropomorphicParams:
    """Parameters of the Anthropomorphic Walker (defaults: Kuo's values, thesis Fig. 3.2).

    Lengths in m, masses as fractions of body mass, inertias in (body mass) m^2,
    ``slope`` in rad (positive uphill), ``gravity`` in m/s^2.
    """

    leg_length: float = 1.0
    leg_com: float = 0.645
    foot_radius: float = 0.3
    torso_mass: float = 0.678
    torso_inertia: float = 0.167
    leg_mass: float = 0.161
    leg_inertia: float = 0.017
    slope: float = 0.0
    gravity: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        check_parameters(self, positive=("leg_length", "leg_mass", "gravity"), nonnegative=(
            "leg_com", "foot_radius", "torso_mass", "torso_inertia", "leg_inertia"))
        if self.foot_radius >= self.leg_length:
            raise ValueError(f"foot_radius ({self.foot_radius}) must be smaller than leg_length ({self.leg_length})")


class AnthropomorphicWalker(PlanarWalker):
    """The Anthropomorphic Walker as named CasADi Functions (see ``PlanarWalker``)."""

    def __init__(self, params: AnthropomorphicParams = AnthropomorphicParams()):
        self.params = params
        super().__init__(_describe(params))


def _describe(prm: AnthropomorphicParams) -> WalkerDescription:
    L, C, R = prm.leg_length, prm.leg_com, prm.foot_radius

    def stance_foot_centre(u):
        return ca.vertcat(-R * u[0], R)

    def hip(u):
        return stance_foot_centre(u) + (L - R) * up(u[0])

    def swing_foot_centre(u):
        return hip(u) + (L - R) * down(u[1])

    def poses(u):
        stance_leg = stance_foot_centre(u) + (C - R) * up(u[0])
        swing_leg = hip(u) + (L - C) * down(u[1])
        h = hip(u)
        return [
            PlanarPose(stance_leg[0], stance_leg[1], u[0]),
            PlanarPose(swing_leg[0], swing_leg[1], u[1]),
            PlanarPose(h[0], h[1], u[0]),
        ]

    def joint_torques(u, ud, p):
        return [JointTorque("hip", p[0] * (u[1] - u[0]), on=0, against=1)]

    def elastic_energy(u, p):
        return 0.5 * p[0] * (u[0] - u[1]) ** 2

    def toe_off_impulse(u, p, poses_):
        stance = poses_[0]
        return planar.point_force(3, 0, stance, ca.vertcat(stance.x, stance.y), p[1] * up(u[0]))

    def heel_strike_guard(u):
        return u[0] + u[1], -u[0]

    def drawing_points(u):
        centre, swing = stance_foot_centre(u), swing_foot_centre(u)
        return [centre - ca.vertcat(0, R), centre, hip(u), swing, swing - ca.vertcat(0, R)]

    return WalkerDescription(
        name="anthropomorphic",
        coordinate_names=("phi1", "phi2"),
        control_names=("kappa", "iota"),
        parts=(
            PlanarPart("stance_leg", prm.leg_mass, prm.leg_inertia),
            PlanarPart("swing_leg", prm.leg_mass, prm.leg_inertia),
            PlanarPart("torso", prm.torso_mass, prm.torso_inertia),
        ),
        poses=poses,
        part_relabel=(1, 0, 2),
        coordinate_relabel=(1, 0),
        joint_torques=joint_torques,
        elastic_energy=elastic_energy,
        stance_foot_centre=stance_foot_centre,
        swing_foot_centre=swing_foot_centre,
        foot_radius=R,
        toe_off_impulse=toe_off_impulse,
        heel_strike_guard=heel_strike_guard,
        drawing_points=drawing_points,
        point_names=("stance_contact", "stance_foot", "hip", "swing_foot", "swing_contact"),
        drawing_lines=(("stance_foot", "hip", "swing_foot"),),
        gravity=gravity_vector(prm.gravity, prm.slope),
        limit_rows=np.zeros((0, 2)),
        limit_names=(),
    )
