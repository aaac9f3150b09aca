"""Small geometry on a motion's joint tracks, shared by the segment lengths and the
initial guess of the kinematic fit: a joint's (T, 3) track in metres (world frame of the
file), unit vectors, and frames from two axes."""

from __future__ import annotations

import numpy as np

from problems.mocap.motion import Motion


def joint_track(motion: Motion, name: str) -> np.ndarray:
    """(T, 3) positions of a joint (NaN where missing or absent); ``pelvis`` falls back to
    the hip midpoint frame by frame."""
    p = motion.joint(name)
    if name == "pelvis":
        mid = 0.5 * (motion.joint("l_hip") + motion.joint("r_hip"))
        p = np.where(np.isnan(p), mid, p)
    return p


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` / |v| along the last axis (NaN where |v| is 0 or NaN)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def axis_frames(y: np.ndarray, z_hint: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations with columns (x, y, z): y along ``y``, z the part of ``z_hint``
    orthogonal to it (NaN where undefined)."""
    y = unit(y)
    z = unit(z_hint - np.sum(z_hint * y, axis=-1, keepdims=True) * y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)
