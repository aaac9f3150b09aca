"""The plain kinematic prior: a smooth random walk on the same DOFs, no physics (for
comparison with the walker priors, issue 13 item 6's occlusion test).

Every DOF follows the damped second-order process (3.17) (``dofs3d.second_order_step``):
the 13 3D DOFs with their Table 3.1 rows (the knees, having no stance/swing roles here,
both use ``KNEE``), the two thigh sagittal angles with ``LEG``, and the pelvis position
(world x, y, z, m) with ``PELVIS_XY``/``PELVIS_Z``: horizontally a constant-velocity
model with Gaussian accelerations (sigma in m/s^2, alpha = 1, no spring), vertically with
its velocity damped (alpha = 0.5 at 30 fps: a walker's pelvis bobs, it does not climb).
The numbers not in the thesis are documented choices: a walker's thigh swings at up to
~4 rad/s and its pelvis speed changes by ~1 m/s within a step.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from problems.track.priors import dofs3d
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions, Pose3D, joints_at_pelvis
from problems.track.priors.dofs3d import DofParams
from problems.track.priors.similarity import leg_length
from problems.track.priors.state import DOF, DOF_NAMES, KinematicState, WalkerState

KNEE = DofParams(0.9, 0.0, 0.0, 300.0, 0.0, math.pi)
LEG = DofParams(0.9, 0.0, 0.0, 100.0, -0.5 * math.pi, 0.5 * math.pi)
PELVIS_XY = DofParams(1.0, 0.0, 0.0, 5.0)
PELVIS_Z = DofParams(0.5, 0.0, 0.0, 2.0)


class KinematicPrior:
    """Second-order random walk on the body's DOFs (``interfaces.MotionPrior``)."""

    joint_names: tuple[str, ...] = JOINT_NAMES

    def __init__(self, fps: float = 30.0, height_m: float | None = None, dims: BodyDimensions | None = None,
                 slope: float = 0.0, dof_rows: dict[str, DofParams] | None = None):
        """``height_m``: stature (m) of the body (default: leg length 1 m, as the walkers);
        ``slope`` (rad) of the ground along the heading."""
        self.fps = float(fps)
        self.dt = 1.0 / self.fps
        self.height_m = height_m
        leg = 1.0 if height_m is None else leg_length(height_m)
        self.dims = dims if dims is not None else BodyDimensions.for_leg_length(leg)
        self.slope = float(slope)
        rows = {**dofs3d.TABLE_3_1, "knee": KNEE, "leg": LEG, "pelvis_xy": PELVIS_XY, "pelvis_z": PELVIS_Z,
                **(dof_rows or {})}  # dof_rows may replace any of them
        names = {"torso_side": "torso_side", "torso_front": "torso_front", "torso_up": "torso_up"}
        psi_rows = [rows[names.get(d, d[2:])] for d in DOF_NAMES]
        psi_rows[DOF["l_knee"]] = psi_rows[DOF["r_knee"]] = rows["knee"]
        self._psi = dofs3d.DofSet(DOF_NAMES, tuple(psi_rows)).arrays(self.dt)
        self._legs = dofs3d.DofSet(("l_leg", "r_leg"), (rows["leg"],) * 2).arrays(self.dt)
        self._pelvis = dofs3d.DofSet(("x", "y", "z"), (rows["pelvis_xy"],) * 2 + (rows["pelvis_z"],)).arrays(self.dt)

    def transition_arrays(self) -> tuple[dict[str, np.ndarray], ...]:
        """The (3.17) parameters (``dofs3d.DofSet.arrays``: alpha at this fps, k, rest, sigma,
        limits) of the pelvis (3), thigh (2) and 3D DOF (13) blocks, in the order
        ``step`` samples them: what a Metropolis move needs for the transition density."""
        return self._pelvis, self._legs, self._psi

    def step(self, state: KinematicState, rng: np.random.Generator) -> KinematicState:
        """Sample every particle's state one frame (1/fps s) later."""
        psi = dofs3d.second_order_step(state.psi, state.psi_prev, self.dt, rng=rng, **self._psi)
        legs = dofs3d.second_order_step(state.legs, state.legs_prev, self.dt, rng=rng, **self._legs)
        pelvis = dofs3d.second_order_step(state.pelvis, state.pelvis_prev, self.dt, rng=rng, **self._pelvis)
        return KinematicState(pelvis, state.pelvis.copy(), legs, state.legs.copy(), psi, state.psi.copy())

    def pose(self, state: KinematicState) -> Pose3D:
        psi = state.psi
        pair = lambda a, b: psi[:, [DOF[a], DOF[b]]]  # noqa: E731
        return Pose3D(heading=psi[:, DOF["torso_up"]], torso_yaw=np.zeros(state.n), torso_side=psi[:, DOF["torso_side"]],
                      torso_front=psi[:, DOF["torso_front"]], leg_angle=state.legs,
                      hip_front=pair("l_hip_front", "r_hip_front"), hip_up=pair("l_hip_up", "r_hip_up"),
                      knee=pair("l_knee", "r_knee"), ankle_side=pair("l_ankle_side", "r_ankle_side"),
                      ankle_front=pair("l_ankle_front", "r_ankle_front"))

    def joints(self, state: KinematicState) -> np.ndarray:
        """World joint positions (N, len(joint_names), 3) in m."""
        return joints_at_pelvis(self.pose(state), self.dims, state.pelvis, self.slope)

    def from_walker(self, walker_prior, start: WalkerState, following: WalkerState) -> KinematicState:
        """The kinematic state with the pose of the walker prior's particles ``start`` and
        the velocities of their motion to ``following`` (one frame later): thigh angles and
        pelvis of ``following`` are evaluated with ``start``'s 3D DOFs (so the velocity is
        the walker's motion, not one frame's DOF noise), the 3D DOFs start at rest velocity."""
        legs = walker_prior.leg_angles(start.x, start.stance_left)
        legs_next = walker_prior.leg_angles(following.x, following.stance_left)
        pelvis = walker_prior.joints(start)[:, JOINT_NAMES.index("pelvis")]
        pelvis_next = walker_prior.joints(dataclasses.replace(following, psi=start.psi))[:, JOINT_NAMES.index("pelvis")]
        return KinematicState(pelvis, 2 * pelvis - pelvis_next, legs, 2 * legs - legs_next, start.psi.copy(),
                              start.psi.copy())

    def initial(self, n: int, rng: np.random.Generator, walker_prior=None, **options) -> KinematicState:
        """N particles with the pose and velocities of a walker prior's initial set: its
        ``initial(n, rng, **options)`` (the same documented initial condition: position,
        heading, speed, step length, phase) gives the pose, one frame of it sampled from
        that prior the velocities; default walker: the AW prior at this prior's fps and height."""
        walker_prior = self._walker(walker_prior)
        start = walker_prior.initial(n, rng, **options)
        return self.from_walker(walker_prior, start, walker_prior.step(start, rng))

    def initial_from_pose(self, joints: np.ndarray, names, n: int, rng: np.random.Generator, walker_prior=None,
                          **options) -> KinematicState:
        """N particles from a 3D pose, through the walker prior's ``initial_from_pose``."""
        walker_prior = self._walker(walker_prior)
        start = walker_prior.initial_from_pose(joints, names, n, rng, **options)
        return self.from_walker(walker_prior, start, walker_prior.step(start, rng))

    def _walker(self, walker_prior):
        if walker_prior is not None:
            return walker_prior
        from problems.track.priors.anthropomorphic import AnthropomorphicPrior

        return AnthropomorphicPrior(fps=self.fps, height_m=self.height_m)
