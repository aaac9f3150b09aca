"""The ground tilt prior around the start plane (not in the thesis; :mod:`problems.smooth.energy`):
its value by hand, that it is off without a start plane or without sigma_tilt, and that world-frame
tracks take sigma_tilt_world where it is set."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from problems.contact.data import plane_normal
from problems.smooth.energy import build_energy
from problems.smooth.smoother import SmoothOptions
from problems.smooth.weights import SIGMA_TILT, SIGMA_TILT_WORLD, Weights

UP = np.array([0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def body() -> Body3D:
    return Body3D(BodyParams(1.7, 70.0, "male"))


def test_tilt_prior_by_hand(body):
    """Start plane tilted (0.02, 0) rad; the ground at (0.03, 0.01) with gravity along its
    normal (E_g of (6.16) zero): the term is sin^2(angle between the normals) / (2 sigma^2)."""
    w = replace(Weights(), sigma_tilt=SIGMA_TILT)
    fns = build_energy(body, ("pelvis",), UP, 30.0, w, contact_segments=("l_foot", "r_foot"), tilt_prior=(0.02, 0.0))
    theta = np.array([0.03, 0.01, 0.0, 0.03, 0.01, 0.0, 0.0, 0.0])
    n0 = np.asarray(plane_normal(0.02, 0.0, UP), float).ravel()
    n = np.asarray(plane_normal(0.03, 0.01, UP), float).ravel()
    by_hand = float(np.sum(np.cross(n0, n) ** 2)) / (2 * SIGMA_TILT**2)
    assert float(fns.gravity(theta)) == pytest.approx(by_hand, rel=1e-9)
    assert by_hand == pytest.approx((math.hypot(0.01, 0.01) / SIGMA_TILT) ** 2 / 2, rel=0.02)
    assert float(fns.gravity(np.array([0.02, 0.0, 0.0, 0.02, 0.0, 0, 0, 0]))) == pytest.approx(0.0, abs=1e-12)
    # no start plane, or Table 6.1 (sigma_tilt None): no term
    assert float(build_energy(body, ("pelvis",), UP, 30.0, w, contact_segments=("l_foot",)).gravity(theta)) == 0.0
    assert float(build_energy(body, ("pelvis",), UP, 30.0, Weights(), contact_segments=("l_foot",),
                              tilt_prior=(0.02, 0.0)).gravity(theta)) == 0.0
    assert SmoothOptions().weights.sigma_tilt == SIGMA_TILT == pytest.approx(math.radians(0.5))
    with pytest.raises(ValueError):
        Weights(sigma_tilt=0.0)


def test_world_frame_tracks_take_sigma_tilt_world(body):
    """The same start plane and environment: a world-frame track's term is sigma_tilt_world's,
    a pelvis-relative one's sigma_tilt's (its gravity-along-up term subtracted: the energy at a
    theta with the tilt prior's start equal to the ground leaves only that term)."""
    w = replace(Weights(), sigma_tilt=SIGMA_TILT, sigma_tilt_world=SIGMA_TILT_WORLD)
    theta = np.array([0.03, 0.01, 0.0, 0.03, 0.01, 0.0, 0.0, 0.0])
    n0 = np.asarray(plane_normal(0.02, 0.0, UP), float).ravel()
    n = np.asarray(plane_normal(0.03, 0.01, UP), float).ravel()
    cross2 = float(np.sum(np.cross(n0, n) ** 2))

    def gravity(root_relative: bool, prior: tuple[float, float]) -> float:
        fns = build_energy(body, ("pelvis",), UP, 30.0, w, root_relative=root_relative,
                           contact_segments=("l_foot", "r_foot"), tilt_prior=prior)
        return float(fns.gravity(theta))

    assert gravity(False, (0.02, 0.0)) == pytest.approx(cross2 / (2 * SIGMA_TILT_WORLD**2), rel=1e-9)
    relative_tilt = gravity(True, (0.02, 0.0)) - gravity(True, (0.03, 0.01))
    assert relative_tilt == pytest.approx(cross2 / (2 * SIGMA_TILT**2), rel=1e-9)
    # unset: world-frame tracks take sigma_tilt
    assert float(build_energy(body, ("pelvis",), UP, 30.0, replace(w, sigma_tilt_world=None),
                              contact_segments=("l_foot",), tilt_prior=(0.02, 0.0)).gravity(theta)) == pytest.approx(
        cross2 / (2 * SIGMA_TILT**2), rel=1e-9)
    assert SmoothOptions().weights.sigma_tilt_world == SIGMA_TILT_WORLD == pytest.approx(math.radians(0.1))
    with pytest.raises(ValueError):
        Weights(sigma_tilt_world=-1.0)
