"""Issue 15 item 3: contact beyond the feet. A synthetic plank on hands and toes: the
estimate, using the contact points of every segment, recovers how much of the weight each
segment group carries."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import Environment, plane_normal, theta_from_environment
from problems.contact.fit import contact_forces, estimate
from problems.contact.forces import SEGMENT_GROUPS, forces
from problems.contact.kinematics import contact_data, kinematics
from problems.contact.synthetic import Drop, hands_and_feet_pose, simulate_drop

UP = np.array([0.0, 0.0, 1.0])
TRUTH = Environment(plane_normal(np.radians(2.0), np.radians(-1.0), UP), 0.05, 15.0, 3.0, 2.0)
FPS = 60.0


@pytest.mark.slow
def test_plank_on_hands_and_feet_recovers_which_parts_carry_the_weight(body):
    """The locked plank dropped 2 cm onto a tilted plane and left to settle (1.5 s): the
    true contact forces (the simulation's law at the truth) put about 0.6 of the weight on
    the hands and 0.4 on the feet. The estimate (plane and law from the motion, reported
    forces by ``problems.contact.distribution``) gives each group's mean vertical force
    within 0.03 body weights of the truth; hands carry more than feet; knees, elbows, seat
    and head carry nothing."""
    drop = Drop(hands_and_feet_pose(body), clearance=0.02, velocity=(0.0, 0.0, 0.0),
                angular_velocity=(0.0, 0.0, 0.0), duration=1.5)
    _, q = simulate_drop(body, TRUTH, drop, FPS)
    kin = kinematics(body, q, FPS)
    data = contact_data(body, kin, UP)
    truth = contact_forces(data, theta_from_environment(TRUTH, UP))
    est = estimate(data)
    assert est.success, est.status
    reported = forces(body, kin, data, est.environment)
    segments = np.array(body.contact_point_segments)[data.point_index]
    weight = body.total_mass * STANDARD_GRAVITY
    share = {}
    for group, parts in SEGMENT_GROUPS.items():
        true_mean = truth[:, np.isin(segments, parts)].sum(axis=1) @ UP
        share[group] = float(np.mean(reported.group_force[group] @ UP) / weight)
        assert share[group] == pytest.approx(float(np.mean(true_mean)) / weight, abs=0.03), group
    hands = share["left_hand"] + share["right_hand"]
    feet = share["left_foot"] + share["right_foot"]
    assert hands > 0.5 and feet > 0.3 and hands > feet
    for group in ("left_knee", "right_knee", "left_elbow", "right_elbow", "seat", "head"):
        assert abs(share[group]) < 0.01, group
