"""The Kneed Walker (thesis §4.1, SPEC §3): torso + two legs of thigh and shank.

State x = (phiTo, phiT1, phiS1, phiT2, phiS2, and their rates): global orientations of
the torso, stance thigh, stance shank, swing thigh and swing shank, counter-clockwise from
the slope normal. Knee flexion is phiT - phiS >= 0 (joint limits at full extension).

Foot geometry (McGeer-style, documented choice): each shank ends in a circular foot of
radius R rigid with the shank. Its centre lies at distance (l_S - R) from the knee along
the shank's downward axis rotated forward by the eccentricity e, i.e. at
knee + (l_S - R) (sin(phiS + e), -cos(phiS + e)); so with the foot centre straight below
the knee the sole is l_S below it. The stance foot rolls without slip: its centre is at
(-R phiS1, R) in the slope frame.

Joint torques (damped springs, per unit body mass):
  stance knee  tauK1 = -kK1 (phiT1 - phiS1) - dK1 (dphiT1 - dphiS1)   thigh1 vs shank1
  swing knee   tauK2 = -kK2 (phiT2 - phiS2 - phi0K2) - dK2 (dphiT2 - dphiS2)
  hip          tauH  = -kH (phiT1 - phiT2)                              thigh1 vs thigh2
  torso        tauTo = -kTo (phiTo - phi0To) - dTo dphiTo              torso vs stance thigh
The torso torque acts on an absolute angle but is reacted at the stance hip, so it is not
conservative; ``energy``'s elastic term holds the knee and hip springs only.

Toe-off: an impulse iota on the stance shank at its ground contact point, directed from
the contact point to the hip, applied together with the heel strike (thesis (4.5)).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics import planar
from dynamics.gravity import STANDARD_GRAVITY
from dynamics.planar import PlanarPart, PlanarPose
from dynamics.walkers.base import JointTorque, PlanarWalker, WalkerDescription
from dynamics.walkers.geometry import down, forward, gravity_vector, up
from dynamics.walkers.params import check_parameters

CONTROL_NAMES = ("kK1", "dK1", "kK2", "dK2", "phi0K2", "kH", "kTo", "phi0To", "dTo", "iota")


@dataclass(frozen=True)
class KneedParams:
    """Parameters of the Kneed Walker (defaults: thesis Fig. 4.1).

    Masses as fractions of body mass, lengths in m (leg length 1), inertias about each
    part's centre of mass in (body mass) m^2. ``*_com`` is the centre-of-mass distance from
    the proximal joint (hip for torso and thigh, knee for shank) along the part's axis;
    ``shank_com_offset`` moves the shank's centre of mass forward off its axis.
    ``foot_eccentricity`` in rad, ``slope`` in rad (positive uphill), ``gravity`` in m/s^2.
    """

    torso_mass: float = 0.676
    torso_inertia: float = 0.0747
    torso_com: float = 0.4194
    thigh_mass: float = 0.1
    thigh_inertia: float = 0.0022
    thigh_length: float = 0.46
    thigh_com: float = 0.2
    shank_mass: float = 0.062
    shank_inertia: float = 0.0016
    shank_length: float = 0.54
    shank_com: float = 0.24
    shank_com_offset: float = 0.01
    foot_radius: float = 0.2
    foot_eccentricity: float = 0.2
    slope: float = 0.0
    gravity: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        check_parameters(
            self,
            positive=("torso_mass", "thigh_mass", "shank_mass", "thigh_length", "shank_length", "gravity"),
            nonnegative=("torso_inertia", "thigh_inertia", "shank_inertia", "foot_radius"),
        )
        if self.foot_radius >= self.shank_length:
            raise ValueError(f"foot_radius ({self.foot_radius}) must be smaller than shank_length ({self.shank_length})")

    @property
    def leg_length(self) -> float:
        return self.thigh_length + self.shank_length


class KneedWalker(PlanarWalker):
    """The Kneed Walker as named CasADi Functions (see ``PlanarWalker``), with knee limits."""

    def __init__(self, params: KneedParams = KneedParams()):
        self.params = params
        super().__init__(_describe(params))


def _describe(prm: KneedParams) -> WalkerDescription:
    R, e = prm.foot_radius, prm.foot_eccentricity
    lT, lS = prm.thigh_length, prm.shank_length

    def shank_com(knee, phi):
        return knee + prm.shank_com * down(phi) + prm.shank_com_offset * forward(phi)

    def stance_foot_centre(u):
        return ca.vertcat(-R * u[2], R)

    def stance_knee(u):
        return stance_foot_centre(u) + (lS - R) * up(u[2] + e)

    def hip(u):
        return stance_knee(u) + lT * up(u[1])

    def swing_knee(u):
        return hip(u) + lT * down(u[3])

    def swing_foot_centre(u):
        return swing_knee(u) + (lS - R) * down(u[4] + e)

    def poses(u):
        h, k1, k2 = hip(u), stance_knee(u), swing_knee(u)
        points = [
            (h + prm.torso_com * up(u[0]), u[0]),
            (h + prm.thigh_com * down(u[1]), u[1]),
            (shank_com(k1, u[2]), u[2]),
            (h + prm.thigh_com * down(u[3]), u[3]),
            (shank_com(k2, u[4]), u[4]),
        ]
        return [PlanarPose(c[0], c[1], theta) for c, theta in points]

    def joint_torques(u, ud, p):
        kK1, dK1, kK2, dK2, phi0K2, kH, kTo, phi0To, dTo = (p[i] for i in range(9))
        return [
            JointTorque("stance_knee", -kK1 * (u[1] - u[2]) - dK1 * (ud[1] - ud[2]), on=1, against=2),
            JointTorque("hip", -kH * (u[1] - u[3]), on=1, against=3),
            JointTorque("swing_knee", -kK2 * (u[3] - u[4] - phi0K2) - dK2 * (ud[3] - ud[4]), on=3, against=4),
            JointTorque("torso", -kTo * (u[0] - phi0To) - dTo * ud[0], on=0, against=1),
        ]

    def elastic_energy(u, p):
        kK1, kK2, phi0K2, kH = p[0], p[2], p[4], p[5]
        return 0.5 * (kK1 * (u[1] - u[2]) ** 2 + kH * (u[1] - u[3]) ** 2 + kK2 * (u[3] - u[4] - phi0K2) ** 2)

    def toe_off_impulse(u, p, poses_):
        contact = stance_foot_centre(u) - ca.vertcat(0, R)
        direction = hip(u) - contact
        push = p[9] * direction / ca.norm_2(direction)
        return planar.point_force(5, 2, poses_[2], contact, push)

    def heel_strike_guard(u):
        return swing_foot_centre(u)[1] - R, swing_foot_centre(u)[0] - stance_foot_centre(u)[0]

    def drawing_points(u):
        f1, f2, h = stance_foot_centre(u), swing_foot_centre(u), hip(u)
        return [
            f1 - ca.vertcat(0, R), f1, stance_knee(u), h, swing_knee(u), f2,
            f2 - ca.vertcat(0, R), h + 2 * prm.torso_com * up(u[0]),
        ]

    return WalkerDescription(
        name="kneed",
        coordinate_names=("phiTo", "phiT1", "phiS1", "phiT2", "phiS2"),
        control_names=CONTROL_NAMES,
        parts=(
            PlanarPart("torso", prm.torso_mass, prm.torso_inertia),
            PlanarPart("stance_thigh", prm.thigh_mass, prm.thigh_inertia),
            PlanarPart("stance_shank", prm.shank_mass, prm.shank_inertia),
            PlanarPart("swing_thigh", prm.thigh_mass, prm.thigh_inertia),
            PlanarPart("swing_shank", prm.shank_mass, prm.shank_inertia),
        ),
        poses=poses,
        part_relabel=(0, 3, 4, 1, 2),
        coordinate_relabel=(0, 3, 4, 1, 2),
        joint_torques=joint_torques,
        elastic_energy=elastic_energy,
        stance_foot_centre=stance_foot_centre,
        swing_foot_centre=swing_foot_centre,
        foot_radius=R,
        toe_off_impulse=toe_off_impulse,
        heel_strike_guard=heel_strike_guard,
        drawing_points=drawing_points,
        point_names=("stance_contact", "stance_foot", "stance_knee", "hip", "swing_knee",
                     "swing_foot", "swing_contact", "head"),
        drawing_lines=(("stance_foot", "stance_knee", "hip", "swing_knee", "swing_foot"), ("hip", "head")),
        gravity=gravity_vector(prm.gravity, prm.slope),
        limit_rows=np.array([[0, 1, -1, 0, 0], [0, 0, 0, 1, -1]], dtype=float),
        limit_names=("stance_knee", "swing_knee"),
    )
