"""Frames past a clip's end (``SmoothOptions.end_frames``, a measured option, not the default):
the inverse dynamics of the smoothing energy takes forward differences (window t: the pose
q_t, velocity (q_t+1 - q_t) / dt, acceleration (q_t+2 - 2 q_t+1 + q_t) / dt^2), so the last
two frames of a stage have no dynamics of their own and a foot may land there for free (no
contact force, no root force asked of it). With n end frames the stage's unknowns run n frames
past the clip's last one: poses without observations, started and prior-pulled (the weak pose
prior) by the last poses continued at their last velocity, and every term of the energy acts
on them; with n = 2 every real frame has its own inverse dynamics. They are dropped before the
next stage and from the result (:func:`trim`), whose torques, root wrench and GRF are then
defined on every real frame.

Measured (session 16, whole corpus cases at 60 Hz against run 8eca87a-60hz's rows;
``python -m bench.smooth_split_case --variant end_frames=2``, ``results/bench/smooth_end_frames``):
run-relative sole float 14.6 -> 0.09 mm but skate 16.7 -> 30.8 mm; jump-global ground and
gravity 0.990 -> 1.026 / 1.027 deg (both item-5 targets lost). Not the default.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from problems.smooth.result import SmoothResult


def extended_times(t: np.ndarray, n: int, rate_hz: float) -> np.ndarray:
    """The stage times ``t`` (s) with ``n`` more frames at ``rate_hz`` after the last."""
    return np.concatenate([t, t[-1] + np.arange(1, n + 1) / rate_hz])


def continued(q: np.ndarray, n: int, quaternion_offsets: tuple[int, ...]) -> np.ndarray:
    """Poses ``q`` (T, n_q) with ``n`` more frames continuing the last one at the last frame's
    velocity (plain coordinates linearly; each quaternion block linearly, then renormalised)."""
    q = np.asarray(q, float)
    if n == 0:
        return q.copy()
    step = q[-1] - q[-2]
    more = q[-1] + np.arange(1, n + 1)[:, None] * step
    for o in quaternion_offsets:
        more[:, o:o + 4] /= np.linalg.norm(more[:, o:o + 4], axis=1, keepdims=True)
    return np.concatenate([q, more])


def trim(result: SmoothResult, n: int) -> SmoothResult:
    """``result`` without its last ``n`` frames (the end frames)."""
    if n == 0:
        return result
    keep = slice(0, len(result.t) - n)
    return replace(result, t=result.t[keep], joints=result.joints[keep], q=result.q[keep],
                   grf={k: v[keep] for k, v in result.grf.items()}, cop={k: v[keep] for k, v in result.cop.items()},
                   joint_torques=result.joint_torques[keep], root_force=result.root_force[keep],
                   root_torque=result.root_torque[keep])
