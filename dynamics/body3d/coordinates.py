"""Generalized coordinates of the 12-part body: names, slices, quaternion handling.

Position ``q`` (35 entries), in this order:
  root position (3, world, m: the pelvis origin = hip-joint midpoint), root quaternion (4,
  pelvis-to-world), one quaternion (w, x, y, z; child-to-parent) per ball joint
  (``BALL_JOINTS`` order), one angle per hinge (rad, ``HINGES`` order).
Velocity ``v`` (29 entries), in the same order:
  root linear velocity (3, world frame, of the pelvis origin, m/s), root angular velocity
  (3, pelvis frame, rad/s), per ball joint the angular velocity of the child relative to
  the parent, in the child frame (3, rad/s), hinge rates (rad/s). This is MuJoCo's
  ``qvel`` convention for free and ball joints.
Quaternion rates follow thesis (2.58): ``qdot = 1/2 q o (0, w)`` with ``w`` in the frame
the quaternion maps from (pelvis frame for the root, child frame for a joint).
Joint torques (23): per ball joint a torque vector in the parent segment frame (3, N m,
acting on the child, its reaction on the parent), then one torque per hinge about its
axis (N m, positive in the direction of positive angle).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics import quaternion as qn
from dynamics.body3d.skeleton import Skeleton


@dataclass(frozen=True)
class Coordinates:
    """Index bookkeeping of ``q``, ``v`` and the joint torques (see the module docstring)."""

    ball_joints: tuple[str, ...]
    hinges: tuple[str, ...]

    @classmethod
    def of(cls, skeleton: Skeleton) -> Coordinates:
        joints = [j for seg in skeleton.segments for j in seg.joints]
        return cls(
            tuple(j.name for j in joints if j.kind == "ball"),
            tuple(j.name for j in joints if j.kind == "hinge"),
        )

    @property
    def n_q(self) -> int:
        return 7 + 4 * len(self.ball_joints) + len(self.hinges)

    @property
    def n_v(self) -> int:
        return 6 + 3 * len(self.ball_joints) + len(self.hinges)

    @property
    def n_tau(self) -> int:
        return 3 * len(self.ball_joints) + len(self.hinges)

    @property
    def quaternion_offsets(self) -> tuple[int, ...]:
        """Start index in ``q`` of every quaternion (root first, then the ball joints)."""
        return (3,) + tuple(7 + 4 * j for j in range(len(self.ball_joints)))

    def q_index(self, joint: str) -> slice:
        """Entries of ``q`` of a joint ("root" gives the root quaternion)."""
        if joint == "root":
            return slice(3, 7)
        if joint in self.ball_joints:
            start = 7 + 4 * self.ball_joints.index(joint)
            return slice(start, start + 4)
        start = 7 + 4 * len(self.ball_joints) + self.hinges.index(joint)
        return slice(start, start + 1)

    def v_index(self, joint: str) -> slice:
        """Entries of ``v`` of a joint ("root" gives the root angular velocity)."""
        if joint == "root":
            return slice(3, 6)
        if joint in self.ball_joints:
            start = 6 + 3 * self.ball_joints.index(joint)
            return slice(start, start + 3)
        start = 6 + 3 * len(self.ball_joints) + self.hinges.index(joint)
        return slice(start, start + 1)

    def tau_index(self, joint: str) -> slice:
        """Entries of the joint-torque vector of a (non-root) joint."""
        if joint in self.ball_joints:
            start = 3 * self.ball_joints.index(joint)
            return slice(start, start + 3)
        start = 3 * len(self.ball_joints) + self.hinges.index(joint)
        return slice(start, start + 1)

    @property
    def q_names(self) -> tuple[str, ...]:
        names = ["root_x", "root_y", "root_z"] + [f"root_q{c}" for c in "wxyz"]
        for j in self.ball_joints:
            names += [f"{j}_q{c}" for c in "wxyz"]
        return tuple(names) + self.hinges

    @property
    def v_names(self) -> tuple[str, ...]:
        names = ["root_vx", "root_vy", "root_vz", "root_wx", "root_wy", "root_wz"]
        for j in self.ball_joints:
            names += [f"{j}_w{c}" for c in "xyz"]
        return tuple(names) + self.hinges

    @property
    def joint_torque_names(self) -> tuple[str, ...]:
        names = [f"{j}_{c}" for j in self.ball_joints for c in "xyz"]
        return tuple(names) + self.hinges

    # ------------------------------------------------------------------ conversions
    def normalize_q(self, q):
        """``q`` with every quaternion divided by its norm (projection onto (2.55)).

        numpy: shape ``(..., n_q)``; casadi (SX/MX/DM): ``n_q x T`` (frames as columns).
        """
        if isinstance(q, (ca.SX, ca.MX, ca.DM)):
            if q.shape[0] != self.n_q:
                raise ValueError(f"expected {self.n_q} rows, got shape {q.shape}")
            rows = [q[i, :] for i in range(self.n_q)]
            for o in self.quaternion_offsets:
                norm = ca.sqrt(sum(rows[o + k] ** 2 for k in range(4)))
                for k in range(4):
                    rows[o + k] = rows[o + k] / norm
            return ca.vertcat(*rows)
        arr = np.array(q, dtype=float)
        if arr.ndim == 0 or arr.shape[-1] != self.n_q:
            raise ValueError(f"expected a last axis of length {self.n_q}, got shape {arr.shape}")
        for o in self.quaternion_offsets:
            block = arr[..., o : o + 4]
            arr[..., o : o + 4] = block / np.linalg.norm(block, axis=-1, keepdims=True)
        return arr

    def qdot_from_v(self, q, v):
        """``qdot`` (35) from ``v`` (29) at ``q`` (as given, not renormalised): identity on
        positions and hinge angles, ``1/2 q o (0, w)`` per quaternion (casadi columns)."""
        parts = [v[0:3], qn.qdot_from_body_angular_velocity(q[3:7], v[3:6])]
        for j in self.ball_joints:
            parts.append(qn.qdot_from_body_angular_velocity(q[self.q_index(j)], v[self.v_index(j)]))
        n = len(self.hinges)
        parts.append(v[self.n_v - n :])
        return ca.vertcat(*parts)

    def v_from_qdot(self, q, qdot):
        """``v`` (29) from ``qdot`` (35) at ``q``: ``w`` = vector part of ``2 q* o qdot``
        per quaternion (2.58), divided by ``||q||^2`` so that it inverts :meth:`qdot_from_v`
        exactly for any non-zero ``q`` (the component of ``qdot`` along ``q`` is dropped)."""

        def omega(idx):
            return qn.body_angular_velocity(q[idx], qdot[idx]) / qn.squared_norm(q[idx])

        parts = [qdot[0:3], omega(slice(3, 7))]
        for j in self.ball_joints:
            parts.append(omega(self.q_index(j)))
        n = len(self.hinges)
        parts.append(qdot[self.n_q - n :])
        return ca.vertcat(*parts)
