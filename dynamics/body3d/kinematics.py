"""Symbolic forward kinematics of the 12-part body, with a local velocity chart.

``segment_poses(skeleton, coords, q, delta)`` gives every segment's world quaternion,
rotation matrix and origin for the pose ``q`` (quaternions assumed unit) moved by the
local coordinates ``delta`` (one per velocity DOF, same order as ``v``):

* root position ``p + delta_p`` (world),
* root quaternion ``q_root o e(delta_w)`` (a rotation by ``delta_w`` in the pelvis frame),
* ball joint ``q_j o e(delta_j)`` (a rotation by ``delta_j`` in the child frame),
* hinge angle ``theta + delta_theta``,

where ``e(a) = (1 - |a|^2/8, a/2)`` is the exponential map ``(cos(|a|/2), sin(|a|/2) a/|a|)``
to second order (it is smooth at ``a = 0``, where the true map's formula is not). Along
``q o e(a(t))`` the body-frame angular velocity is ``w = adot - 1/2 a x adot + O(|a|^2)``
(thesis (2.58)), so on a motion passing ``delta = 0`` at time t with ``d delta/dt = v``:
``w = v`` and ``dw/dt = d^2 delta/dt^2`` (the term ``-1/2 adot x adot`` vanishes). The
first and second derivatives of any kinematic quantity with respect to ``delta`` at
``delta = 0`` are therefore exactly what the TMT method needs with ``v`` as generalized
velocities (thesis §2.3: angular velocities, not quaternion rates, are the velocity DOFs,
and the unit-norm constraints never enter).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from dynamics import quaternion as qn
from dynamics.body3d.coordinates import Coordinates
from dynamics.body3d.skeleton import Point, Skeleton


def exp_map_2nd_order(a: ca.SX) -> ca.SX:
    """``(1 - |a|^2/8, a/2)``: the rotation by vector ``a`` (rad) as a quaternion, exact to
    second order in ``a`` (its norm is ``1 + |a|^4/64``)."""
    return ca.vertcat(1 - ca.dot(a, a) / 8, a / 2)


@dataclass(frozen=True)
class SegmentPose:
    """World quaternion (4x1), rotation matrix (3x3) and origin (3x1) of one segment."""

    quaternion: ca.SX
    rotation: ca.SX
    origin: ca.SX

    def point(self, local) -> ca.SX:
        """World position of a point with segment coordinates ``local`` (m)."""
        return self.origin + self.rotation @ ca.DM(local)


def segment_poses(skeleton: Skeleton, coords: Coordinates, q: ca.SX, delta: ca.SX | None = None) -> dict[str, SegmentPose]:
    """Poses of all segments at ``q`` displaced by the local chart ``delta`` (module docstring)."""
    if delta is None:
        delta = ca.SX.zeros(coords.n_v)
    poses: dict[str, SegmentPose] = {}
    for seg in skeleton.segments:
        if seg.parent is None:
            origin = q[0:3] + delta[0:3]
            quat = qn.product(q[3:7], exp_map_2nd_order(delta[3:6]))
        else:
            parent = poses[seg.parent]
            origin = parent.point(seg.anchor)
            quat = parent.quaternion
            for joint in seg.joints:
                qi, vi = coords.q_index(joint.name), coords.v_index(joint.name)
                if joint.kind == "ball":
                    local = qn.product(q[qi], exp_map_2nd_order(delta[vi]))
                else:
                    local = qn.from_axis_angle(ca.DM(joint.axis), q[qi] + delta[vi])
                quat = qn.product(quat, local)
        poses[seg.name] = SegmentPose(quat, qn.rotation_matrix(quat), origin)
    return poses


def point_positions(poses: dict[str, SegmentPose], points: tuple[Point, ...]) -> ca.SX:
    """World positions (3 x len(points)) of points fixed in segments."""
    return ca.horzcat(*(poses[p.segment].point(p.position) for p in points))
