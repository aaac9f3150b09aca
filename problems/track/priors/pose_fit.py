"""A 3D pose (joint positions) read as walker quantities, to start particles from it.

World z up, ground z = 0 (as the priors). The heading is the direction of the left-hip
-> right-hip line turned by +90 degrees about z (so the person faces it); thigh angles are
the walker's sagittal convention (``body_pose``): the angle a with hip -> knee direction
f sin a - n cos a in the heading's (f, n) plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from problems.track.priors.body_pose import plane_axes


@dataclass(frozen=True)
class WalkerPoseFit:
    """``heading`` (rad), ``position`` (2,) pelvis ground point (m), ``stance_left``,
    ``stance_angle``/``swing_angle`` thigh angles (rad), ``torso_lean`` (rad, forward
    positive), ``knees`` (2,) [left, right] flexion (rad, >= 0), ``stance_line``/``swing_line``
    the sagittal angles (rad) of the hip -> ankle lines (``WalkerPrior.leg_line``)."""

    heading: float
    position: np.ndarray
    stance_left: bool
    stance_angle: float
    swing_angle: float
    torso_lean: float
    knees: np.ndarray
    stance_line: float = 0.0
    swing_line: float = 0.0


def fit_walker_pose(joints: np.ndarray, names: list[str], slope: float = 0.0) -> WalkerPoseFit:
    """Walker quantities of one pose; needs the hips, knees and ankles (ValueError otherwise);
    the torso lean needs ``neck`` (0 without it)."""
    need = ("l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle")
    missing = [j for j in need if j not in names or not np.all(np.isfinite(joints[names.index(j)]))]
    if missing:
        raise ValueError(f"pose lacks {missing}: cannot start a walker from it")
    at = {j: joints[names.index(j)] for j in names}
    across = at["l_hip"] - at["r_hip"]
    heading = float(np.arctan2(-across[0], across[1]))
    axes = plane_axes(np.array([heading]), slope)[0]
    f, n = axes[:, 0], axes[:, 2]
    pelvis = 0.5 * (at["l_hip"] + at["r_hip"])

    def sagittal(top: np.ndarray, bottom: np.ndarray) -> float:
        d = bottom - top
        return float(np.arctan2(f @ d, -(n @ d)))

    thighs = [sagittal(at[f"{s}_hip"], at[f"{s}_knee"]) for s in "lr"]
    shanks = [sagittal(at[f"{s}_knee"], at[f"{s}_ankle"]) for s in "lr"]
    # flexion thigh - shank taken in [-pi/2, 3pi/2) (so a folded knee near pi is not wrapped), then to [0, pi]
    knees = np.clip(np.mod(np.array(thighs) - np.array(shanks) + 0.5 * np.pi, 2 * np.pi) - 0.5 * np.pi, 0.0, np.pi)
    stance_left = bool(at["l_ankle"][2] <= at["r_ankle"][2])
    k = 0 if stance_left else 1
    lean = 0.0
    if "neck" in at and np.all(np.isfinite(at["neck"])):
        d = at["neck"] - pelvis
        lean = float(np.arctan2(f @ d, n @ d))
    lines = [sagittal(at[f"{s}_hip"], at[f"{s}_ankle"]) for s in "lr"]
    return WalkerPoseFit(heading, pelvis[:2].copy(), stance_left, thighs[k], thighs[1 - k], lean, knees,
                         lines[k], lines[1 - k])
