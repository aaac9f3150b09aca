"""Gravity tied to the ground's normal at second order on world-frame tracks (not in the thesis;
:data:`problems.smooth.weights.SIGMA_G_TIE_WORLD`): the gravity Function against the two ties by
hand, that pelvis-relative tracks do not carry it, and that it is the smoother's default."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from problems.contact.data import plane_normal
from problems.smooth.energy import build_energy
from problems.smooth.smoother import SmoothOptions
from problems.smooth.weights import SIGMA_G_TIE_WORLD, Weights

UP = np.array([0.0, 0.0, 1.0])
THETA = np.array([0.03, 0.01, 0.0, 0.02, 0.0, 0.0, 0.0, 0.0])     # ground (0.03, 0.01), gravity (0.02, 0) rad


@pytest.fixture(scope="module")
def body() -> Body3D:
    return Body3D(BodyParams(1.7, 70.0, "male"))


def gravity_term(body: Body3D, weights: Weights, root_relative: bool) -> float:
    fns = build_energy(body, ("pelvis",), UP, 30.0, weights, root_relative=root_relative,
                       contact_segments=("l_foot",))
    return float(fns.gravity(THETA))


def test_world_frame_tie_by_hand(body):
    """(6.16)'s (n . dir_g + 1)^2 / (2 sigma_g^2) plus |n x dir_g|^2 / (2 sigma^2) = sin^2 / (2 sigma^2)."""
    w = replace(Weights(), sigma_g_tie_world=SIGMA_G_TIE_WORLD)
    n = np.asarray(plane_normal(0.03, 0.01, UP), float).ravel()
    dir_g = -np.asarray(plane_normal(0.02, 0.0, UP), float).ravel()
    quartic = (n @ dir_g + 1) ** 2 / (2 * w.sigma_g**2)
    angle = math.acos(-n @ dir_g)
    by_hand = quartic + math.sin(angle) ** 2 / (2 * SIGMA_G_TIE_WORLD**2)
    assert gravity_term(body, w, False) == pytest.approx(by_hand, rel=1e-9)
    assert gravity_term(body, Weights(), False) == pytest.approx(quartic, rel=1e-9)
    # 0.0141 rad (0.81 deg) apart the quadratic tie is 4 sigma_g^2 / (sigma^2 angle^2) = 200x the quartic one
    assert (by_hand - quartic) / quartic == pytest.approx(4 * w.sigma_g**2 / (SIGMA_G_TIE_WORLD * angle) ** 2, rel=1e-3)
    assert (by_hand - quartic) / quartic > 100


def test_relative_tracks_do_not_carry_it(body):
    w = replace(Weights(), sigma_g_tie_world=SIGMA_G_TIE_WORLD)
    assert gravity_term(body, w, True) == gravity_term(body, Weights(), True)


def test_default_and_validation():
    assert SmoothOptions().weights.sigma_g_tie_world == SIGMA_G_TIE_WORLD == 1e-4
    for bad in (0.0, -1e-4, math.inf):
        with pytest.raises(ValueError):
            Weights(sigma_g_tie_world=bad)
