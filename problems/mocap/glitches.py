"""Frames where a whole recorded pose jumps: data glitches no physical force explains.

A looped or stitched clip (the DeepMimic files repeat a half cycle and its mirror image)
or a tracker that swaps identities makes every joint jump between two frames at once.
Physical events move a few joints sharply (a heel strike stops one foot) but never the
whole body, so the statistic per frame is the median over joints of the acceleration
magnitude |p_{k+1} - 2 p_k + p_{k-1}| / dt^2, and a frame is a pose jump when that median
is more than ``threshold`` robust standard deviations (1.4826 MAD) above its median over
frames. Both frames whose second difference straddles the jump are flagged.
"""

from __future__ import annotations

import warnings

import numpy as np

DEFAULT_THRESHOLD = 8.0


def pose_jump_frames(positions: np.ndarray, fps: float, threshold: float = DEFAULT_THRESHOLD) -> np.ndarray:
    """(T,) bool: frames of ``positions`` (T, J, 3; NaN = missing) inside a pose jump.
    The first and last frames (no centred second difference) are never flagged."""
    p = np.asarray(positions, float)
    flags = np.zeros(len(p), dtype=bool)
    if len(p) < 3:
        return flags
    acceleration = np.linalg.norm(p[2:] - 2 * p[1:-1] + p[:-2], axis=2) * fps**2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN frames give NaN, not a flag
        per_frame = np.nanmedian(acceleration, axis=1)
    finite = np.isfinite(per_frame)
    if finite.sum() < 3:
        return flags
    centre = np.median(per_frame[finite])
    spread = 1.4826 * np.median(np.abs(per_frame[finite] - centre))
    if spread == 0:
        return flags
    flags[1:-1] = finite & ((per_frame - centre) > threshold * spread)
    return flags
