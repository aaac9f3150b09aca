"""What a smoothing run returns: :class:`SmoothResult` (the contract between the smoother,
its CLI writer, the plots, the video and the evaluation).

Frames: world frame of the input motion file (right-handed, metres, seconds).
The ground is the plane ``ground_normal . p = ground_offset``; ``gravity_direction`` is the
unit vector along which gravity pulls (about ``-ground_normal`` on level ground).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np


@dataclass(frozen=True)
class StageReport:
    """One stage of the staged refinement (thesis ch. 6: data rate up to the output rate)."""

    rate_hz: float          # frame rate of this stage (Hz)
    n_frames: int
    solver_status: str      # IPOPT's return status
    iterations: int
    objective: float        # total energy at the end of the stage
    wall_time_s: float
    remaining_decrease: float = float("nan")   # the exact Newton decrement at the stage's end (inf: not positive definite)


@dataclass(frozen=True, eq=False)
class SmoothResult:
    """A physically realistic reconstruction of one motion, at ``fps`` (Hz).

    Arrays are indexed by output frame first. ``joints`` holds all 22 FORMATS.md joints
    (``joint_names``) computed from the fitted poses ``q`` (Body3D coordinates,
    ``q_names``). Forces are in N (world frame), torques in N m, COP in m on the plane
    (NaN where the foot carries less than 2 % of body weight). ``energy`` holds the value of
    each energy term of SPEC section 6 at the optimum (names as in the smoother's docs).
    ``status`` is "solved" only when every stage converged; otherwise "failed" with ``reason``.
    """

    fps: float
    t: np.ndarray                              # (T,) s, from 0 at the first input frame
    joint_names: tuple[str, ...]
    joints: np.ndarray                         # (T, 22, 3) m
    q: np.ndarray                              # (T, n_q)
    q_names: tuple[str, ...]
    ground_normal: np.ndarray                  # (3,) unit
    ground_offset: float                       # m
    gravity_direction: np.ndarray              # (3,) unit
    contact: Mapping[str, float]               # contact-law parameters by name
    grf: Mapping[str, np.ndarray]              # "left"/"right" -> (T, 3) N
    cop: Mapping[str, np.ndarray]              # "left"/"right" -> (T, 3) m
    joint_torques: np.ndarray                  # (T, 23) N m
    torque_names: tuple[str, ...]
    root_force: np.ndarray                     # (T, 3) N, residual force on the pelvis
    root_torque: np.ndarray                    # (T, 3) N m, about the pelvis origin
    energy: Mapping[str, float]
    status: str                                # "solved" or "failed"
    reason: str
    iterations: int                            # IPOPT iterations summed over stages
    mass_kg: float
    stages: tuple[StageReport, ...] = field(default_factory=tuple)
