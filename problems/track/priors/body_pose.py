"""Walker state + 3D DOFs -> world joint positions (FORMATS.md names), for N particles.

The 3D body (thesis Fig. 3.5) is one rigid upper body (pelvis, lumbar, neck, head,
shoulders; no arms), ball-and-socket hips, hinge knees, 2-DOF ankles and rigid feet.
Rigid forward kinematics, so every segment length is constant by construction.

Frames. The walker's sagittal plane is placed in the world (z up, ground z = 0) by a
heading theta (rad, ccw about z from the world x axis) and the slope gamma (rad, positive
uphill): forward f = (cos g cos t, cos g sin t, sin g), left l = (-sin t, cos t, 0),
normal n = f x l. Rotations about these axes: "side" about l, "front" about f, "up" about n.

Angles (rad):
* ``leg_angle`` (N, 2) [left, right]: each thigh's sagittal angle, the walker's convention
  (ccw from the slope normal, the leg's direction hip -> knee is f sin a - n cos a, so a
  leg whose foot is behind the hip has a negative angle);
* ``hip_front`` (abduction, positive moves the foot away from the midline), ``hip_up``
  (rotation about the thigh's long axis, positive turns the toes outward), ``knee``
  (flexion >= 0, shank angle = thigh angle - knee), ``ankle_side`` (dorsiflexion,
  positive lifts the toes), ``ankle_front`` (inversion, positive lifts the inner edge),
  each (N, 2) [left, right];
* ``torso_side`` (forward lean of the upper body from the normal, positive forward),
  ``torso_front`` (roll about f, positive lifts the left hip), ``torso_yaw`` (turn of the
  upper body and the hip line about n relative to the heading, positive to the left),
  each (N,). The legs swing in the heading's plane (plus their own 3D DOFs).

The body is placed either by the stance foot (walker priors: the point of the stance
sole at ``contact_along`` m from the heel is put at the world point ``contact``, the
walker's rolling contact) or by the pelvis position (kinematic prior).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JOINT_NAMES = ("pelvis", "lumbar", "neck", "head", "l_shoulder", "r_shoulder", "l_hip", "r_hip",
               "l_knee", "r_knee", "l_ankle", "r_ankle", "l_heel", "r_heel", "l_mtp", "r_mtp", "l_toe", "r_toe")
"""Joints a prior's ``joints()`` returns, in this order (a subset of the FORMATS.md vocabulary)."""


@dataclass(frozen=True)
class BodyDimensions:
    """Segment dimensions (m) of the 3D body. ``for_leg_length`` derives them from the
    hip-to-sole length with stature fractions close to de Leva's (thigh 24.25 %, shank
    24.93 %, hips 1.53 m tall at 0.53 of stature)."""

    thigh: float
    shank: float
    ankle_height: float
    heel_back: float
    mtp_forward: float
    toe_forward: float
    hip_width: float
    lumbar_height: float
    neck_height: float
    head_height: float
    shoulder_width: float
    shoulder_drop: float

    @classmethod
    def for_leg_length(cls, leg: float = 1.0) -> "BodyDimensions":
        h = leg / 0.53
        thigh, shank = 0.2425 * h, 0.2493 * h
        return cls(thigh=thigh, shank=shank, ankle_height=leg - thigh - shank, heel_back=0.038 * h,
                   mtp_forward=0.076 * h, toe_forward=0.114 * h, hip_width=0.1 * h, lumbar_height=0.1 * h,
                   neck_height=0.3 * h, head_height=0.17 * h, shoulder_width=0.2 * h, shoulder_drop=0.025 * h)

    @property
    def sole_length(self) -> float:
        """Heel to toe tip along the sole (m)."""
        return self.heel_back + self.toe_forward


def plane_axes(heading: np.ndarray, slope: float) -> np.ndarray:
    """(N, 3, 3) columns f, l, n of each particle's sagittal frame in world coordinates."""
    c, s = np.cos(heading), np.sin(heading)
    cg, sg = np.cos(slope), np.sin(slope)
    f = np.stack([cg * c, cg * s, np.full_like(c, sg)], axis=-1)
    left = np.stack([-s, c, np.zeros_like(c)], axis=-1)
    n = np.cross(f, left)
    return np.stack([f, left, n], axis=-1)


def rotation(axis: int, angle: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations by ``angle`` about body axis 0 (f), 1 (l) or 2 (n), right-handed."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i], out[..., j, j] = c, c
    out[..., i, j], out[..., j, i] = -s, s
    return out


def _apply(r: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("nij,nj->ni", r, v)


def _chain(r: np.ndarray, *rotations: np.ndarray) -> np.ndarray:
    for q in rotations:
        r = np.einsum("nij,njk->nik", r, q)
    return r


@dataclass(frozen=True)
class Pose3D:
    """The 3D DOFs of N particles (see the module docstring for each angle)."""

    heading: np.ndarray
    torso_yaw: np.ndarray
    torso_side: np.ndarray
    torso_front: np.ndarray
    leg_angle: np.ndarray
    hip_front: np.ndarray
    hip_up: np.ndarray
    knee: np.ndarray
    ankle_side: np.ndarray
    ankle_front: np.ndarray


def relative_joints(pose: Pose3D, dims: BodyDimensions, slope: float = 0.0) -> np.ndarray:
    """(N, J, 3) joints in world axes relative to the pelvis (JOINT_NAMES order)."""
    n = pose.heading.shape[0]
    frame = plane_axes(pose.heading, slope)
    turned = _chain(frame, rotation(2, pose.torso_yaw))
    torso = _chain(turned, rotation(1, pose.torso_side), rotation(0, pose.torso_front))
    hips = _chain(turned, rotation(0, pose.torso_front))
    up = lambda r, h: _apply(r, np.tile([0.0, 0.0, h], (n, 1)))  # noqa: E731
    out = {"pelvis": np.zeros((n, 3)), "lumbar": up(torso, dims.lumbar_height), "neck": up(torso, dims.neck_height)}
    out["head"] = out["neck"] + up(torso, dims.head_height)
    for k, (side, sign) in enumerate((("l", 1.0), ("r", -1.0))):
        out[f"{side}_shoulder"] = out["neck"] + _apply(torso, np.tile([0.0, sign * dims.shoulder_width / 2,
                                                                       -dims.shoulder_drop], (n, 1)))
        hip = _apply(hips, np.tile([0.0, sign * dims.hip_width / 2, 0.0], (n, 1)))
        thigh = _chain(frame, rotation(1, -pose.leg_angle[:, k]), rotation(0, sign * pose.hip_front[:, k]),
                       rotation(2, sign * pose.hip_up[:, k]))
        shank = _chain(thigh, rotation(1, pose.knee[:, k]))
        foot = _chain(shank, rotation(1, -pose.ankle_side[:, k]), rotation(0, -sign * pose.ankle_front[:, k]))
        knee = hip + up(thigh, -dims.thigh)
        ankle = knee + up(shank, -dims.shank)
        sole = lambda x: ankle + _apply(foot, np.tile([x, 0.0, -dims.ankle_height], (n, 1)))  # noqa: E731
        out[f"{side}_hip"], out[f"{side}_knee"], out[f"{side}_ankle"] = hip, knee, ankle
        out[f"{side}_heel"], out[f"{side}_mtp"], out[f"{side}_toe"] = (
            sole(-dims.heel_back), sole(dims.mtp_forward), sole(dims.toe_forward))
    return np.stack([out[name] for name in JOINT_NAMES], axis=1)


def joints_on_contact(pose: Pose3D, dims: BodyDimensions, stance_left: np.ndarray, contact: np.ndarray,
                      contact_along: np.ndarray, slope: float = 0.0) -> np.ndarray:
    """(N, J, 3) world joints with the stance sole's point ``contact_along`` (N,) m from
    the heel (clipped to the sole) at the world point ``contact`` (N, 3)."""
    rel = relative_joints(pose, dims, slope)
    heel = np.where(stance_left[:, None], rel[:, JOINT_NAMES.index("l_heel")], rel[:, JOINT_NAMES.index("r_heel")])
    toe = np.where(stance_left[:, None], rel[:, JOINT_NAMES.index("l_toe")], rel[:, JOINT_NAMES.index("r_toe")])
    d = np.clip(contact_along, 0.0, dims.sole_length)[:, None] / dims.sole_length
    point = heel + d * (toe - heel)
    return rel + (contact - point)[:, None, :]


def joints_at_pelvis(pose: Pose3D, dims: BodyDimensions, pelvis: np.ndarray, slope: float = 0.0) -> np.ndarray:
    """(N, J, 3) world joints with the pelvis at ``pelvis`` (N, 3)."""
    return relative_joints(pose, dims, slope) + pelvis[:, None, :]
