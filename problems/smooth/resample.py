"""Pose sequences between frame rates: linear interpolation of plain coordinates and
spherical linear interpolation (slerp) of quaternions (thesis ch. 6's staged refinement);
observations onto a stage's frames."""

from __future__ import annotations

import numpy as np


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
                   quaternion_offsets: tuple[int, ...]) -> np.ndarray:
    """Poses ``q`` (T, n_q) at times ``t_src`` evaluated at ``t_dst`` (clamped to the
    source span): plain coordinates linearly, each quaternion block by slerp."""
    t_dst = np.clip(t_dst, t_src[0], t_src[-1])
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
