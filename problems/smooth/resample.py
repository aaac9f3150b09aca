"""Pose sequences between frame rates (thesis ch. 6's staged refinement) and observations
onto a stage's frames.

Between stages the poses are interpolated by a cubic spline (:func:`resample_poses`, the
default): plain coordinates componentwise, each quaternion block componentwise along a
sign-continuous track and renormalised. The thesis's slerp (linear in angle) has a kink at
every source frame, so at the doubled rate the accelerations alternate between twice the
source's and zero and the next stage starts with its torque-smoothness term inflated by
that zig-zag; the spline's accelerations vary linearly between source frames.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

METHODS = ("cubic", "slerp")


def stage_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """Frame times 0, 1/rate, ... up to ``duration_s`` (s)."""
    n = int(np.floor(duration_s * rate_hz + 1e-6)) + 1
    return np.arange(n) / rate_hz


def slerp(a: np.ndarray, b: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Rows of unit quaternions ``a``, ``b`` (N, 4) interpolated at fractions ``u`` (N,)
    along the shorter arc."""
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    dot = np.sum(a * b, axis=1)
    b = np.where(dot[:, None] < 0, -b, b)
    dot = np.abs(dot)
    angle = np.arccos(np.clip(dot, -1.0, 1.0))
    small = angle < 1e-6
    sin = np.where(small, 1.0, np.sin(angle))
    wa = np.where(small, 1 - u, np.sin((1 - u) * angle) / sin)
    wb = np.where(small, u, np.sin(u * angle) / sin)
    out = wa[:, None] * a + wb[:, None] * b
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def resample_poses(q: np.ndarray, t_src: np.ndarray, t_dst: np.ndarray,
                   quaternion_offsets: tuple[int, ...], method: str = "cubic") -> np.ndarray:
    """Poses ``q`` (T, n_q) at times ``t_src`` (s) evaluated at ``t_dst`` (clamped to the
    source span). ``method`` "cubic" (module docstring; "not-a-knot" ends, a source of
    fewer than 4 frames falls back to "slerp") or "slerp": plain coordinates linearly, each
    quaternion block by slerp."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    q = np.asarray(q, float)
    t_dst = np.clip(t_dst, t_src[0], t_src[-1])
    if method == "cubic" and len(t_src) >= 4:
        track = q.copy()
        for o in quaternion_offsets:
            block = track[:, o:o + 4] / np.linalg.norm(track[:, o:o + 4], axis=1, keepdims=True)
            # q and -q are the same rotation: flip each frame onto its predecessor's side
            flips = np.cumprod(np.where(np.sum(block[1:] * block[:-1], axis=1) < 0, -1.0, 1.0))
            block[1:] *= flips[:, None]
            track[:, o:o + 4] = block
        out = CubicSpline(t_src, track, axis=0)(t_dst)
        for o in quaternion_offsets:
            out[:, o:o + 4] /= np.linalg.norm(out[:, o:o + 4], axis=1, keepdims=True)
        return out
    i = np.clip(np.searchsorted(t_src, t_dst, side="right") - 1, 0, len(t_src) - 2)
    u = (t_dst - t_src[i]) / (t_src[i + 1] - t_src[i])
    out = (1 - u)[:, None] * q[i] + u[:, None] * q[i + 1]
    for o in quaternion_offsets:
        out[:, o:o + 4] = slerp(q[i, o:o + 4], q[i + 1, o:o + 4], u)
    return out


def observations_at(positions: np.ndarray, weights: np.ndarray, fps: float,
                    t_stage: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The data frames on a stage's frames: data frame j goes to the nearest stage frame
    (time error at most half a stage frame); where several data frames share one, the
    nearest is kept; stage frames without data get weight 0. Returns (T, J, 3), (T, J)."""
    rate = 1.0 / (t_stage[1] - t_stage[0])
    T = len(t_stage)
    y = np.zeros((T,) + positions.shape[1:])
    w = np.zeros((T, positions.shape[1]))
    best = np.full(T, np.inf)
    t_data = np.arange(len(positions)) / fps
    k = np.rint(t_data * rate).astype(int)
    for j, (kj, tj) in enumerate(zip(k, t_data)):
        if 0 <= kj < T and abs(tj - t_stage[kj]) < best[kj]:
            best[kj] = abs(tj - t_stage[kj])
            y[kj], w[kj] = positions[j], weights[j]
    return y, w
