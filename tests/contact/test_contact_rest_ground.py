"""The feet's rest geometry measured against the ground's plane, not the file's up
(problems.contact.rest_ground): a body standing flat on a slope."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dynamics.body3d import Body3D, BodyParams
from problems.contact.rest_ground import rest_lengths, rest_normal
from problems.contact.support_plane import MIN_FRAMES, MIN_SPAN_M
from problems.contact.uncertainty import Uncertainty
from problems.mocap.lengths import estimate_lengths
from problems.mocap.motion import JOINT_NAMES, Motion, Subject

LENGTHS = {"thigh": 0.431, "shank": 0.402, "upper_arm": 0.297, "forearm": 0.263, "hip_width": 0.176,
           "shoulder_width": 0.352, "shoulder_drop": 0.052, "ankle_height": 0.071, "foot": 0.251,
           "lower_trunk": 0.121, "mid_trunk": 0.189, "upper_trunk": 0.207, "head_neck": 0.238,
           "heel_height": 0.0, "toe_height": 0.02, "mtp_height": 0.03}
FOOT_KEYS = ("ankle_height", "heel_height", "toe_height", "mtp_height")


def _on_a_slope(degrees: float, axis=(1.0, 1.0, 0.0), frames: int = 30) -> tuple[Motion, np.ndarray]:
    """The body standing in its reference pose (feet flat, soles on z = 0) with the whole
    scene turned by ``degrees`` about a horizontal ``axis``: the feet rest flat on the
    slope of normal R e_z, which the file's up (z) does not know. Returns the motion and the normal."""
    body = Body3D(BodyParams(1.74, 68.0, "female", lengths=LENGTHS))
    reference = np.asarray(body.landmarks(body.reference_q())).reshape(3, -1, order="F").T
    rotation = Rotation.from_rotvec(np.radians(degrees) * np.asarray(axis) / np.linalg.norm(axis)).as_matrix()
    stature = float(reference[JOINT_NAMES.index("head"), 2])
    positions = np.repeat((reference @ rotation.T)[None], frames, axis=0)
    motion = Motion(30.0, (0.0, 0.0, 1.0), "slope", JOINT_NAMES, positions,
                    subject=Subject(mass_kg=68.0, height_m=stature, sex="female"))
    return motion, rotation @ np.array([0.0, 0.0, 1.0])


def test_rest_lengths_against_the_slope_recover_the_foot():
    """On a 6 deg slope the rest rule against up tilts the sole (heel and toe heights off by
    > 5 mm); against the slope's normal it gives the body's foot back within 0.5 mm."""
    motion, normal = _on_a_slope(6.0)
    against_up = estimate_lengths(motion)
    against_slope = rest_lengths(motion, normal)
    assert max(abs(against_up.get(k, 0.0) - LENGTHS[k]) for k in ("heel_height", "toe_height")) > 0.005
    for key in FOOT_KEYS:
        assert against_slope.get(key, 0.0) == pytest.approx(LENGTHS[key], abs=5e-4), key


def test_rest_lengths_on_level_ground_are_estimate_lengths():
    """With the normal equal to up nothing changes."""
    motion, normal = _on_a_slope(0.0)
    assert rest_lengths(motion, normal) == estimate_lengths(motion)


def _spread(plane_prior: bool, support: dict | None) -> Uncertainty:
    return Uncertainty(np.zeros(6), np.zeros(6, bool), 1.0, 2.0, plane_prior, support=support)


def test_rest_normal_only_when_the_prior_was_needed_and_the_support_points_span_a_plane():
    """The support plane's normal when the estimate needed the prior and the plane has enough
    support frames spread wide enough, determined or not (its std is judged after the refit)."""
    tilted = [0.0, 0.1, 0.995]
    spanned = {"normal": tilted, "determined": False, "frames": MIN_FRAMES, "span_m": 2 * MIN_SPAN_M}
    assert rest_normal(_spread(False, spanned)) is None
    assert rest_normal(_spread(True, None)) is None
    assert rest_normal(_spread(True, {**spanned, "frames": MIN_FRAMES - 1})) is None
    assert rest_normal(_spread(True, {**spanned, "span_m": 0.5 * MIN_SPAN_M})) is None
    normal = rest_normal(_spread(True, spanned))
    assert np.allclose(normal, np.array(tilted) / np.linalg.norm(tilted))
