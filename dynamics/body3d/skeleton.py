"""The 12-part skeleton as plain numbers: segments, joints, landmarks, contact points.

Reference pose (every quaternion the identity, every hinge angle zero): standing upright,
arms hanging down at the sides, feet flat, toes along +x. World and every segment frame
are then aligned: x forward, y to the subject's left, z up (metres). Each segment frame
has its origin at the segment's proximal joint:

=============  ==========================================  ==========================
segment        origin (proximal joint)                     de Leva rows (mass, inertia)
=============  ==========================================  ==========================
pelvis         midpoint of the hip joint centres            lower_trunk (navel-hips)
thorax         lumbar joint (navel height, above pelvis)    mid_trunk + upper_trunk
                                                            + head_neck, combined
l/r_upper_arm  shoulder joint centre                        upper_arm
l/r_forearm    elbow joint centre                           forearm + hand, combined
l/r_thigh      hip joint centre (y = +-hip_width/2)         thigh
l/r_shank      knee joint centre                            shank
l/r_foot       ankle joint centre                           foot
=============  ==========================================  ==========================

All trunk landmarks (hip midpoint, navel/lumbar, xiphoid, cervicale = ``neck``, vertex =
``head``) lie on the vertical line through the hip midpoint; limbs hang straight down
from their proximal joints; each CM lies on its segment's proximal-distal line as de Leva
tabulates it (trunk rows are measured from their upper end). Principal axes: sagittal
(de Leva) = x, transverse = y, longitudinal = z, except the foot, whose longitudinal axis
(heel-toe) is x and sagittal axis is z. The sole is ``ankle_height`` below the ankle; the
foot's heel (pternion), ball (``mtp``) and toe tip are at x = -0.20, +0.52 and +0.80 foot
lengths from the ankle, ``heel_height``, ``mtp_height`` and ``toe_height`` above the sole
(default 0: on it); the foot CM lies on the heel-toe line.

Joints (angles in rad, right-handed about the axis given in the parent-side frame):

* ``root`` free joint of the pelvis; ``lumbar`` (pelvis-thorax), ``l/r_shoulder``,
  ``l/r_hip``: ball joints, unit quaternion child-to-parent, ``R_child = R_parent R(q)``.
* ``l/r_elbow``: hinge about -y of the upper arm: positive flexes (hand moves forward).
* ``l/r_knee``: hinge about +y of the thigh: positive flexes (foot moves backward).
* ``l/r_ankle_flex``: hinge about -y of the shank: positive dorsiflexes (toes up).
* ``l/r_ankle_pron``: hinge about the foot's long axis after flexion, +x for the left
  and -x for the right foot: positive pronates/everts (sole turns outward) on both feet.
  ``R_foot = R_shank R(-y, flex) R(+-x, pron)``.

Contact points: a ring of 8 (every 45 degrees, starting at +x, counter-clockwise about
the segment's longitudinal axis) around the distal end of every segment but the feet:
pelvis (around the hip midpoint), thorax (around the head, at vertex height minus the
ring radius), upper arms (elbow), forearms (hand tip, 3rd metacarpale), thighs (knee),
shanks (ankle). Radius: the uniform cylinder with the longitudinal radius of gyration
(``sqrt(2) r_long``) of the segment beyond the ring (forearm at the elbow, shank at the
knee, foot at the ankle; the segment's own at the pelvis, head and hand). Feet: 4 points
on the sole, heel corners at the pternion line (half-width 0.3 foot widths) and toe
corners midway between the ball and the toe tip (half-width 0.4 foot widths), named
``<foot>_heel_medial``, ``_heel_lateral``, ``_toe_medial``, ``_toe_lateral``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from dynamics import rigid_body
from dynamics.anthropometry import SegmentParameters
from dynamics.body3d.params import BodyParams, Dimensions, dimensions

SEGMENT_NAMES: tuple[str, ...] = (
    "pelvis",
    "thorax",
    "l_upper_arm",
    "r_upper_arm",
    "l_forearm",
    "r_forearm",
    "l_thigh",
    "r_thigh",
    "l_shank",
    "r_shank",
    "l_foot",
    "r_foot",
)
"""The 12 parts; parents come before children."""

LANDMARK_NAMES: tuple[str, ...] = (
    "pelvis", "lumbar", "neck", "head",
    "l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist",
    "l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle",
    "l_heel", "r_heel", "l_toe", "r_toe", "l_mtp", "r_mtp",
)  # fmt: skip
"""The FORMATS.md joint names, all of which the body predicts."""

FOOT_HEEL_X, FOOT_MTP_X, FOOT_TOE_X = -0.20, 0.52, 0.80
"""Heel, ball and toe tip along the foot (x, in foot lengths from the ankle)."""

RING_SIZE = 8


@dataclass(frozen=True)
class JointAxis:
    """One joint of a segment: ``kind`` is "free", "ball" or "hinge"; ``axis`` (unit,
    frame before this joint's rotation) only for hinges."""

    name: str
    kind: str
    axis: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Segment:
    """A rigid part: its parent, where its origin sits in the parent frame (``anchor``, m),
    the joints between them applied in order (``R = R_parent R_1 R_2 ...``, all at the
    origin), and its mass properties in its own frame (CM in m, inertia about the CM in
    kg m^2)."""

    name: str
    parent: str | None
    anchor: np.ndarray
    joints: tuple[JointAxis, ...]
    mass: rigid_body.MassProperties


@dataclass(frozen=True)
class Point:
    """A point fixed in segment ``segment`` at ``position`` (m, segment frame)."""

    name: str
    segment: str
    position: np.ndarray


@dataclass(frozen=True)
class Skeleton:
    """Segments (parents first), landmarks and contact points of one subject."""

    dimensions: Dimensions
    segments: tuple[Segment, ...]
    landmarks: tuple[Point, ...]
    contact_points: tuple[Point, ...]

    def segment(self, name: str) -> Segment:
        return next(s for s in self.segments if s.name == name)


def _vec(*xyz: float) -> np.ndarray:
    arr = np.array(xyz, dtype=float)
    arr.flags.writeable = False
    return arr


def _part(seg: SegmentParameters, top: float) -> rigid_body.MassProperties:
    """A de Leva segment with principal axes along x (sagittal), y (transverse), z
    (longitudinal), whose proximal end is at height ``top`` and which extends along -z."""
    z = top - seg.cm_from_proximal
    inertia = np.diag([seg.moments.sagittal, seg.moments.transverse, seg.moments.longitudinal])
    return rigid_body.MassProperties(seg.mass, np.array([0.0, 0.0, z]), inertia)


def _ring_radius(seg: SegmentParameters) -> float:
    rg = math.sqrt(seg.moments.longitudinal / seg.mass)
    return math.sqrt(2.0) * rg


def _ring(segment: str, centre: np.ndarray, radius: float) -> list[Point]:
    points = []
    for k in range(RING_SIZE):
        a = 2 * math.pi * k / RING_SIZE
        offset = np.array([radius * math.cos(a), radius * math.sin(a), 0.0])
        points.append(Point(f"{segment}_ring{k}", segment, _vec(*(centre + offset))))
    return points


def build_skeleton(params: BodyParams) -> Skeleton:
    """The skeleton of ``params`` (see the module docstring for the geometry)."""
    dims = dimensions(params)
    s: Mapping[str, SegmentParameters] = dims.segments
    g = dims.geometry
    l_lower, l_mid, l_up, l_hn = (s[n].length for n in ("lower_trunk", "mid_trunk", "upper_trunk", "head_neck"))
    l_ua, l_fa, l_hand = s["upper_arm"].length, s["forearm"].length, s["hand"].length
    l_th, l_sh, l_ft = s["thigh"].length, s["shank"].length, s["foot"].length
    z_neck = l_mid + l_up  # cervicale in the thorax frame
    z_head = z_neck + l_hn  # vertex
    h_ankle, w_foot = g["ankle_height"], g["foot_width"]

    pelvis_mass = _part(s["lower_trunk"], l_lower)
    thorax_mass = rigid_body.combine(
        [_part(s["mid_trunk"], l_mid), _part(s["upper_trunk"], z_neck), _part(s["head_neck"], z_head)]
    )
    upper_arm_mass = _part(s["upper_arm"], 0.0)
    forearm_mass = rigid_body.combine([_part(s["forearm"], 0.0), _part(s["hand"], -l_fa)])
    thigh_mass, shank_mass = _part(s["thigh"], 0.0), _part(s["shank"], 0.0)
    foot = s["foot"]
    foot_mass = rigid_body.MassProperties(
        foot.mass,
        np.array([FOOT_HEEL_X * l_ft + foot.cm_from_proximal, 0.0, -h_ankle]),
        np.diag([foot.moments.longitudinal, foot.moments.transverse, foot.moments.sagittal]),
    )

    segments = [
        Segment("pelvis", None, _vec(0, 0, 0), (JointAxis("root", "free"),), pelvis_mass),
        Segment("thorax", "pelvis", _vec(0, 0, l_lower), (JointAxis("lumbar", "ball"),), thorax_mass),
    ]
    for side, sign in (("l", 1.0), ("r", -1.0)):
        segments.append(
            Segment(f"{side}_upper_arm", "thorax", _vec(0, sign * g["shoulder_width"] / 2, z_neck - g["shoulder_drop"]),
                    (JointAxis(f"{side}_shoulder", "ball"),), upper_arm_mass)
        )  # fmt: skip
    for side in ("l", "r"):
        segments.append(
            Segment(f"{side}_forearm", f"{side}_upper_arm", _vec(0, 0, -l_ua),
                    (JointAxis(f"{side}_elbow", "hinge", (0.0, -1.0, 0.0)),), forearm_mass)
        )  # fmt: skip
    for side, sign in (("l", 1.0), ("r", -1.0)):
        segments.append(
            Segment(f"{side}_thigh", "pelvis", _vec(0, sign * g["hip_width"] / 2, 0),
                    (JointAxis(f"{side}_hip", "ball"),), thigh_mass)
        )  # fmt: skip
    for side in ("l", "r"):
        segments.append(
            Segment(f"{side}_shank", f"{side}_thigh", _vec(0, 0, -l_th),
                    (JointAxis(f"{side}_knee", "hinge", (0.0, 1.0, 0.0)),), shank_mass)
        )  # fmt: skip
    for side, sign in (("l", 1.0), ("r", -1.0)):
        joints = (
            JointAxis(f"{side}_ankle_flex", "hinge", (0.0, -1.0, 0.0)),
            JointAxis(f"{side}_ankle_pron", "hinge", (sign, 0.0, 0.0)),
        )
        segments.append(Segment(f"{side}_foot", f"{side}_shank", _vec(0, 0, -l_sh), joints, foot_mass))
    order = {name: i for i, name in enumerate(SEGMENT_NAMES)}
    segments.sort(key=lambda seg: order[seg.name])

    sole = -h_ankle
    landmarks = [
        Point("pelvis", "pelvis", _vec(0, 0, 0)),
        Point("lumbar", "thorax", _vec(0, 0, 0)),
        Point("neck", "thorax", _vec(0, 0, z_neck)),
        Point("head", "thorax", _vec(0, 0, z_head)),
    ]
    per_side = (
        ("shoulder", "upper_arm", (0, 0, 0)),
        ("elbow", "forearm", (0, 0, 0)),
        ("wrist", "forearm", (0, 0, -l_fa)),
        ("hip", "thigh", (0, 0, 0)),
        ("knee", "shank", (0, 0, 0)),
        ("ankle", "foot", (0, 0, 0)),
        ("heel", "foot", (FOOT_HEEL_X * l_ft, 0, sole + g["heel_height"])),
        ("toe", "foot", (FOOT_TOE_X * l_ft, 0, sole + g["toe_height"])),
        ("mtp", "foot", (FOOT_MTP_X * l_ft, 0, sole + g["mtp_height"])),
    )
    for name, seg, pos in per_side:
        for side in ("l", "r"):
            landmarks.append(Point(f"{side}_{name}", f"{side}_{seg}", _vec(*pos)))
    landmark_order = {name: i for i, name in enumerate(LANDMARK_NAMES)}
    landmarks.sort(key=lambda p: landmark_order[p.name])

    r_head = _ring_radius(s["head_neck"])
    rings = {
        "pelvis": (np.zeros(3), _ring_radius(s["lower_trunk"])),
        "thorax": (np.array([0, 0, z_head - r_head]), r_head),
        "upper_arm": (np.array([0, 0, -l_ua]), _ring_radius(s["forearm"])),
        "forearm": (np.array([0, 0, -l_fa - l_hand]), _ring_radius(s["hand"])),
        "thigh": (np.array([0, 0, -l_th]), _ring_radius(s["shank"])),
        "shank": (np.array([0, 0, -l_sh]), _ring_radius(foot)),
    }
    contacts: list[Point] = []
    for seg in SEGMENT_NAMES:
        base = seg[2:] if seg[:2] in ("l_", "r_") else seg
        if base in rings:
            centre, radius = rings[base]
            contacts.extend(_ring(seg, centre, radius))
        elif base == "foot":
            lateral = 1.0 if seg.startswith("l_") else -1.0
            x_heel, x_toe = FOOT_HEEL_X * l_ft, 0.5 * (FOOT_MTP_X + FOOT_TOE_X) * l_ft
            for corner, x, half in (("heel", x_heel, 0.3 * w_foot), ("toe", x_toe, 0.4 * w_foot)):
                contacts.append(Point(f"{seg}_{corner}_medial", seg, _vec(x, -lateral * half, sole)))
                contacts.append(Point(f"{seg}_{corner}_lateral", seg, _vec(x, lateral * half, sole)))
    return Skeleton(dims, tuple(segments), tuple(landmarks), tuple(contacts))
