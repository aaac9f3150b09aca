"""The starting poses of the kinematic fit, frame by frame from the data.

**Initial guess** (:func:`initial_guess`), per frame from the data: root at the pelvis (or
  the hip midpoint), pelvis frame from the hip line (y) and the pelvis-lumbar direction (z,
  else the nominal up); thorax from the shoulder line and the lumbar-neck (or -head)
  direction; each upper arm / thigh from its proximal-distal direction, its twist from the
  plane of the elbow / knee (or, for a nearly straight leg, the heel-toe direction), the
  hinge angle from the angle between the segments; ankle flexion from the heel-toe
  direction; what a frame lacks is copied from the nearest frame that has it, and what
  no frame has stays at the reference pose. (The fit also converges from the reference
  joint angles with only the root from the data, in about twice the iterations.)

"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from dynamics.body3d import Body3D
from dynamics.quaternion import hemisphere_continuous
from problems.mocap.joint_geometry import axis_frames, joint_track, unit
from problems.mocap.motion import Motion

HINGE_FLEX_BOUNDS = (math.radians(-20.0), math.radians(170.0))
"""Elbow and knee flexion range (rad): removes the twist-by-180-degrees mirror solution."""


def _limb(parent: np.ndarray, top: np.ndarray, mid: np.ndarray, end: np.ndarray,
          hint: np.ndarray, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """World rotation of a limb segment hanging from ``top`` to ``mid`` (its -z) whose hinge
    at ``mid`` bends the next segment (towards ``end``) to ``sign`` x for positive angles,
    and that hinge angle. ``hint`` (T, 3, world) sets the twist where the hinge is straight."""
    z = unit(top - mid)
    d = unit(end - mid)
    perp = d - np.sum(d * z, axis=1, keepdims=True) * z
    h = hint - np.sum(hint * z, axis=1, keepdims=True) * z
    h = np.where(np.isnan(h), parent[:, :, 0], h)  # no hint: the parent's x
    x = unit(sign * perp + 0.1 * unit(h))
    x = np.where(np.isnan(x), unit(h), x)  # no distal point: the hint alone
    R = np.stack([x, np.cross(z, x), z], axis=-1)
    angle = np.arctan2(sign * np.sum(d * x, axis=1), -np.sum(d * z, axis=1))
    return R, angle


def _fill(values: np.ndarray, default: np.ndarray) -> np.ndarray:
    """Rows with NaN take the nearest row without; all-NaN gives ``default``."""
    ok = np.all(np.isfinite(values), axis=1)
    if not ok.any():
        return np.broadcast_to(default, values.shape).copy()
    good = np.flatnonzero(ok)
    idx = np.arange(len(values))
    nearest = good[np.clip(np.searchsorted(good, idx), 0, len(good) - 1)]
    left = good[np.clip(np.searchsorted(good, idx) - 1, 0, len(good) - 1)]
    nearest = np.where(np.abs(left - idx) <= np.abs(nearest - idx), left, nearest)
    return values[nearest]


def _relative_quaternion(R_parent: np.ndarray, R_child: np.ndarray) -> np.ndarray:
    R = np.einsum("tji,tjk->tik", R_parent, R_child)
    out = np.full((len(R), 4), np.nan)
    ok = np.all(np.isfinite(R), axis=(1, 2))
    if ok.any():
        xyzw = Rotation.from_matrix(R[ok]).as_quat()
        out[ok] = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    return out


def initial_guess(body: Body3D, motion: Motion) -> np.ndarray:
    """(T, n_q) starting poses from the data (module docstring), hemisphere-continuous."""
    c = body.coordinates
    T = motion.n_frames
    P = {n: joint_track(motion, n) for n in body.landmark_names}
    up = np.broadcast_to(motion.up, (T, 3))
    q = np.tile(body.reference_q(), (T, 1))

    root = _fill(P["pelvis"], q[0, 0:3])
    z_pelvis = np.where(np.isnan(P["lumbar"]), up, P["lumbar"] - root)
    R_pelvis = axis_frames(P["l_hip"] - P["r_hip"], z_pelvis)
    R_pelvis = _fill_rotation(R_pelvis)
    neck = np.where(np.isnan(P["neck"]), P["head"], P["neck"])
    neck = np.where(np.isnan(neck), 0.5 * (P["l_shoulder"] + P["r_shoulder"]), neck)
    z_thorax = np.where(np.isnan(neck - P["lumbar"]), R_pelvis[:, :, 2], neck - P["lumbar"])
    y_thorax = P["l_shoulder"] - P["r_shoulder"]
    y_thorax = np.where(np.isnan(y_thorax), R_pelvis[:, :, 1], y_thorax)
    R_thorax = _fill_rotation(axis_frames(y_thorax, z_thorax))
    quats = {"root": _relative_quaternion(np.broadcast_to(np.eye(3), (T, 3, 3)), R_pelvis),
             "lumbar": _relative_quaternion(R_pelvis, R_thorax)}
    angles: dict[str, np.ndarray] = {}
    for side in "lr":
        R_arm, elbow = _limb(R_thorax, P[f"{side}_shoulder"], P[f"{side}_elbow"], P[f"{side}_wrist"],
                             R_thorax[:, :, 0], +1.0)
        quats[f"{side}_shoulder"] = _relative_quaternion(R_thorax, R_arm)
        angles[f"{side}_elbow"] = elbow
        toe = np.where(np.isnan(P[f"{side}_toe"]), P[f"{side}_mtp"], P[f"{side}_toe"])
        heel = np.where(np.isnan(P[f"{side}_heel"]), P[f"{side}_ankle"], P[f"{side}_heel"])
        along = toe - heel
        R_thigh, knee = _limb(R_pelvis, P[f"{side}_hip"], P[f"{side}_knee"], P[f"{side}_ankle"],
                              along, -1.0)
        quats[f"{side}_hip"] = _relative_quaternion(R_pelvis, R_thigh)
        angles[f"{side}_knee"] = knee
        # shank = thigh after the knee (about +y); ankle flexion about -y: toes up is positive
        R_knee = Rotation.from_rotvec(np.outer(np.nan_to_num(knee), [0.0, 1.0, 0.0])).as_matrix()
        R_shank = np.einsum("tij,tjk->tik", R_thigh, R_knee)
        f = np.einsum("tji,tj->ti", R_shank, unit(along))
        angles[f"{side}_ankle_flex"] = np.arctan2(f[:, 2], f[:, 0])
    lo, hi = HINGE_FLEX_BOUNDS
    for name, value in angles.items():
        sl = c.q_index(name)
        col = _fill(value[:, None], np.zeros(1))[:, 0]
        if name.endswith(("elbow", "knee")):
            col = np.clip(col, lo + 1e-3, hi - 1e-3)
        q[:, sl] = col[:, None]
    for name, value in quats.items():
        sl = c.q_index(name)
        q[:, sl] = hemisphere_continuous(_fill(value, np.array([1.0, 0, 0, 0])))
    q[:, 0:3] = root
    return q


def _fill_rotation(R: np.ndarray) -> np.ndarray:
    flat = _fill(R.reshape(len(R), 9), np.eye(3).ravel())
    return flat.reshape(-1, 3, 3)
