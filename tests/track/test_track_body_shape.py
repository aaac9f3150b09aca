"""Body parts as tapered elliptical cylinders: sizes from the anthropometry, projections."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from dynamics.anthropometry import MASS_DISTRIBUTION, SEGMENT_LENGTHS, Sex
from problems.mocap.motion import JOINT_NAMES
from problems.track.body_shape import PART_SPECS, BodyShape
from problems.track.camera import look_at


def _standing(height=1.75):
    """A simple upright pose (z up, facing +x, left = +y)."""
    h = height
    p = {"pelvis": (0, 0, 0.53 * h), "lumbar": (0, 0, 0.62 * h), "neck": (0, 0, 0.82 * h), "head": (0, 0, h),
         "l_shoulder": (0, 0.11 * h, 0.81 * h), "r_shoulder": (0, -0.11 * h, 0.81 * h),
         "l_elbow": (0, 0.12 * h, 0.63 * h), "r_elbow": (0, -0.12 * h, 0.63 * h),
         "l_wrist": (0, 0.12 * h, 0.48 * h), "r_wrist": (0, -0.12 * h, 0.48 * h),
         "l_hip": (0, 0.05 * h, 0.53 * h), "r_hip": (0, -0.05 * h, 0.53 * h),
         "l_knee": (0, 0.05 * h, 0.29 * h), "r_knee": (0, -0.05 * h, 0.29 * h),
         "l_ankle": (0, 0.05 * h, 0.04 * h), "r_ankle": (0, -0.05 * h, 0.04 * h),
         "l_heel": (-0.03 * h, 0.05 * h, 0), "r_heel": (-0.03 * h, -0.05 * h, 0),
         "l_toe": (0.12 * h, 0.05 * h, 0), "r_toe": (0.12 * h, -0.05 * h, 0),
         "l_mtp": (0.08 * h, 0.05 * h, 0.01 * h), "r_mtp": (0.08 * h, -0.05 * h, 0.01 * h)}
    return np.array([p[n] for n in JOINT_NAMES], dtype=float)


def test_sizes_follow_the_radii_of_gyration():
    for height in (1.6, 1.9):
        body = BodyShape(JOINT_NAMES, height, "male")
        specs = {s.name: s for s in PART_SPECS}
        for part in body.parts:
            spec = specs[part.name]
            k = (MASS_DISTRIBUTION[Sex.MALE][spec.segment].radii_of_gyration.longitudinal / 100
                 * SEGMENT_LENGTHS[spec.segment].male / 100 * height)
            mean = part.semi_axes.mean(axis=0)
            assert np.sum(mean ** 2) / 4 == pytest.approx(k ** 2, rel=1e-12)  # uniform elliptical cylinder
            assert mean[0] / mean[1] == pytest.approx(spec.aspect, rel=1e-12)
    thigh = BodyShape(JOINT_NAMES, 1.75).parts[BodyShape(JOINT_NAMES, 1.75).part_names.index("l_thigh")]
    assert thigh.semi_axes.mean() == pytest.approx(0.089, abs=5e-4)  # the module doc's number


def test_subsets_of_joints():
    opensim = ("pelvis", "lumbar", "head", "l_shoulder", "r_shoulder", "l_hip", "r_hip", "l_knee", "r_knee",
               "l_ankle", "r_ankle", "l_heel", "r_heel", "l_toe", "r_toe", "l_mtp", "r_mtp")
    body = BodyShape(opensim, 1.83)
    assert "torso" in body.part_names and "head" not in body.part_names and "l_upper_arm" not in body.part_names
    with pytest.raises(ValueError, match="no body part"):
        BodyShape(("pelvis", "head"), 1.75)


def test_front_and_side_widths_of_the_torso():
    """Seen from 20 m, the projected trunk width is 2 a from the front and 2 b from the side."""
    body = BodyShape(JOINT_NAMES, 1.75)
    X = _standing()
    t = body.part_names.index("torso")
    a, b = body.parts[t].semi_axes[0]
    f = 2000.0
    for eye, expected in (((20.0, 0, 1.2), a), ((0, 20.0, 1.2), b)):
        cam = look_at(eye, (0, 0, 1.2), (0, 0, 1), f, (640, 480))
        _, w, z = body.quads(cam, X, JOINT_NAMES)
        np.testing.assert_allclose(w[t] * z[t] / f, expected, rtol=2e-3)


def test_quads_lie_in_the_hull_polygons_and_painter_order():
    body = BodyShape(JOINT_NAMES, 1.75)
    X = _standing()
    rot = np.array([[np.cos(0.7), -np.sin(0.7), 0], [np.sin(0.7), np.cos(0.7), 0], [0, 0, 1]])
    X = X @ rot.T  # turned, so parts overlap
    cam = look_at((4.0, -1.0, 1.6), (0, 0, 0.9), (0, 0, 1), 600.0, (640, 480))
    polys = body.polygons(cam, X, JOINT_NAMES, samples=64)
    depths = [d for _, _, d in polys]
    assert depths == sorted(depths, reverse=True)
    q, w, _ = body.quads(cam, X, JOINT_NAMES)
    for name, poly, _ in polys:
        i = body.part_names.index(name)
        hull = cv2.convexHull(poly.astype(np.float32))
        assert len(hull) == len(poly)  # already convex
        d = q[i, 1] - q[i, 0]
        n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
        for k in (0, 1):
            for sign in (-1, 1):
                corner = q[i, k] + sign * w[i, k] * n
                # the quad puts the projected half-width along the image normal of the axis,
                # the true silhouette point is off it by perspective: ~1 px at 4 m
                assert cv2.pointPolygonTest(hull, tuple(map(float, corner)), True) > -1.5, name
