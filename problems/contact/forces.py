"""From an estimated environment to forces: contact forces, per-foot ground reaction and
centre of pressure, forces per segment group, root wrench with and without contact, and
joint torques (the step after :mod:`problems.contact.fit`).

The reported contact forces are those of :mod:`problems.contact.distribution`: at every
frame they supply the root wrench the motion needs, pushing only, spread over the points
the estimated plane and law put in contact, and together they meet the clip's
impulse-momentum balance (why: that module's docstring). The law's own
forces at the estimate are kept beside them (``law_contact``, ``law_foot_force``): they are
what the plane and law parameters were fitted with."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynamics.body3d import Body3D
from dynamics.contact import ContactLaw
from dynamics.gravity import STANDARD_GRAVITY, gravity_vector
from problems.contact.data import ContactData, Environment, theta_from_environment
from problems.contact.distribution import distribute
from problems.contact.fit import contact_forces
from problems.contact.kinematics import Kinematics


@dataclass(frozen=True)
class Forces:
    """Everything the estimate implies per output frame (SI, world frame)."""

    contact: np.ndarray           # (T', Nc, 3) N (problems.contact.distribution)
    foot_force: dict              # "left"/"right" -> (T', 3) N, sum over that foot's points
    foot_cop: dict                # "left"/"right" -> (T', 3) m, NaN while unloaded
    root_force: np.ndarray        # (T', 3) N with the contact model
    root_torque: np.ndarray       # (T', 3) N m about the pelvis origin
    root_force_no_contact: np.ndarray
    root_torque_no_contact: np.ndarray
    joint_torques: np.ndarray     # (T', 23) N m
    group_force: dict             # SEGMENT_GROUPS name -> (T', 3) N, sum over the group's points
    law_contact: np.ndarray       # (T', Nc, 3) N, the contact law's forces at the estimate
    law_foot_force: dict          # "left"/"right" -> (T', 3) N, from law_contact


# the ground reaction "on a foot" is everything below the knee: the sole points and the
# ring around the distal end of the shank (the ankle), which touches the ground whenever
# the foot rolls onto its edge or the ground sits above the soles
FOOT_SEGMENTS = {"left": ("l_foot", "l_shank"), "right": ("r_foot", "r_shank")}
COP_MIN_FORCE = 0.02  # fraction of body weight below which a foot counts as unloaded
SEGMENT_GROUPS = {
    "left_foot": ("l_foot", "l_shank"), "right_foot": ("r_foot", "r_shank"),
    "left_knee": ("l_thigh",), "right_knee": ("r_thigh",),
    "left_hand": ("l_forearm",), "right_hand": ("r_forearm",),
    "left_elbow": ("l_upper_arm",), "right_elbow": ("r_upper_arm",),
    "seat": ("pelvis",), "head": ("thorax",),
}
"""Which segments' contact points (8 around each segment's distal end, 4 under each foot)
make each reported group: the thigh's ring is the knee, the forearm's the hand, the
upper arm's the elbow, the pelvis's the seat, the thorax's (incl. head) the head."""


def forces(body: Body3D, kin: Kinematics, data: ContactData, env: Environment,
           law: ContactLaw = ContactLaw(), untrusted: np.ndarray | None = None) -> Forces:
    """Contact forces, per-foot ground reaction and centre of pressure, root wrench with and
    without contact, and joint torques for the estimated environment; ``untrusted`` (T',)
    bool: the frames whose needed wrench the recording does not determine (pose jumps),
    which take the clip's impulse-momentum gap first (``problems.contact.distribution``)."""
    theta = theta_from_environment(env, data.up)
    kept = distribute(data, env, law, untrusted=untrusted)
    wrench = data.root0 + np.einsum("tij,tj->ti", data.maps, kept.reshape(len(kept), -1))
    n = len(kin.frames)
    contact = np.zeros((n, len(body.contact_point_names), 3))
    contact[:, data.point_index] = kept
    law_contact = np.zeros_like(contact)
    law_contact[:, data.point_index] = contact_forces(data, theta, law)
    points = np.asarray(body.contact_points.map(n)(kin.q.T)).reshape(3, -1, n, order="F").transpose(2, 1, 0)
    tau = body.inverse_dynamics.map(n)(kin.q.T, kin.v.T, kin.vdot.T,
                                       contact.transpose(2, 1, 0).reshape(3, -1, order="F"),
                                       np.tile(gravity_vector(data.up), (n, 1)).T)[0]
    segments = np.array(body.contact_point_segments)
    foot_force, foot_cop, law_foot_force = {}, {}, {}
    weight = body.total_mass * STANDARD_GRAVITY
    for side, names in FOOT_SEGMENTS.items():
        mask = np.isin(segments, names)
        total = contact[:, mask].sum(axis=1)
        normal_load = contact[:, mask] @ env.normal
        foot_force[side] = total
        law_foot_force[side] = law_contact[:, mask].sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cop = np.einsum("tp,tpi->ti", normal_load, points[:, mask]) / normal_load.sum(axis=1, keepdims=True)
        cop = cop - np.outer(cop @ env.normal - env.offset, env.normal)  # onto the plane
        cop[normal_load.sum(axis=1) < COP_MIN_FORCE * weight] = np.nan
        foot_cop[side] = cop
    groups = {name: contact[:, np.isin(segments, parts)].sum(axis=1) for name, parts in SEGMENT_GROUPS.items()}
    return Forces(contact, foot_force, foot_cop, wrench[:, :3], wrench[:, 3:], data.root0[:, :3],
                  data.root0[:, 3:], np.asarray(tau).T, groups, law_contact, law_foot_force)
