"""The support term of the smoothing energy (not in the thesis; :mod:`problems.smooth.energy`):
its value by hand on a tiny case, its rate rescaling, and that it turns the energy's
ranking of a pelvis-relative track: a ballistic flight costs less than standing on the
ground without it, more with it (issue 12 item 2, the corpus's relative clips flew)."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from dynamics.gravity import STANDARD_GRAVITY
from problems.smooth.energy import build_energy, sequence_energy
from problems.smooth.smoother import SmoothOptions
from problems.smooth.weights import SUPPORT_WEIGHT, Weights

UP = np.array([0.0, 0.0, 1.0])
LEVEL = np.array([0.0, 0.0, 0.0, 0.0, 0.0, *np.log([10.0, 2.0, 3.0])])   # level ground at 0, gravity -z
NAMES = ("pelvis", "l_knee", "r_toe")
SOLES = ("l_foot", "r_foot")


@pytest.fixture(scope="module")
def body() -> Body3D:
    return Body3D(BodyParams(1.7, 70.0, "male"))


@pytest.fixture(scope="module")
def relative(body):
    """(energy without, energy with the support term) of a pelvis-relative track at 30 Hz."""
    w = Weights()
    return (build_energy(body, NAMES, UP, 30.0, w, root_relative=True, contact_segments=SOLES),
            build_energy(body, NAMES, UP, 30.0, replace(w, a_support=SUPPORT_WEIGHT), root_relative=True,
                         contact_segments=SOLES))


def _support_by_hand(heights: np.ndarray, a: float, s: float = 0.01, tau: float = 0.002) -> float:
    h = -tau * math.log(np.sum(np.exp(-heights / tau)))
    h_plus = 0.5 * (h + math.sqrt(h * h + tau * tau))
    return a * math.log1p(h_plus**2 / s**2)


def test_support_term_by_hand(body, relative):
    """Reference pose: the 8 sole points at z = 0, so h = -tau log 8 = -4.2 mm, h+ = 0.23 mm
    and the term a log(1 + h+^2/s^2) = 0.052 (a = 100, s = 1 cm); 5 cm up: h = 45.8 mm,
    h+ = h to 1e-3 and the term 309; a world-frame track (a_support_world 0) has none."""
    without, with_ = relative
    q = body.reference_q()
    z = np.asarray(body.contact_points(q))[2]
    segs = np.array(body.contact_point_segments)
    soles = z[np.isin(segs, SOLES)]
    assert np.abs(soles).max() < 1e-12 and len(soles) == 8
    none = np.zeros((3, 3)), np.zeros(3)
    on_ground = float(with_.frame(q, LEVEL, *none)[4])
    assert on_ground == pytest.approx(_support_by_hand(soles, 100.0), rel=1e-9)
    assert on_ground == pytest.approx(0.0519, abs=1e-4)
    q_up = q.copy()
    q_up[2] += 0.05
    up = float(with_.frame(q_up, LEVEL, *none)[4])
    assert up == pytest.approx(_support_by_hand(soles + 0.05, 100.0), rel=1e-9)
    assert up == pytest.approx(100.0 * math.log1p(((0.05 - 0.002 * math.log(8)) / 0.01) ** 2), rel=1e-3)
    assert float(without.frame(q_up, LEVEL, *none)[4]) == 0.0
    world = build_energy(body, NAMES, UP, 30.0, replace(Weights(), a_support=SUPPORT_WEIGHT), contact_segments=SOLES)
    assert float(world.frame(q_up, LEVEL, *none)[4]) == 0.0


def test_support_weights_rescale_with_the_rate():
    """A weight per frame: at N Hz times 30 / N, so a clip's sum means the same at every rate."""
    w = replace(Weights(), a_support=100.0, a_support_world=10.0).at_rate(120.0)
    assert (w.a_support, w.a_support_world) == pytest.approx((25.0, 2.5), rel=1e-12)
    assert SmoothOptions().weights.a_support == SUPPORT_WEIGHT
    assert SmoothOptions().weights.a_support_world == 0.0
    with pytest.raises(ValueError):
        Weights(a_support=-1.0)


def test_a_relative_track_prefers_flying_without_the_support_term_and_not_with_it(body, relative):
    """Six frames at 30 Hz of a body standing still, observed at its own landmarks relative
    to the pelvis: on the ground (soles at z = 0, the contact carries the weight) or on a
    ballistic parabola 0.5 m up (the same relative data, no contact, no root force). Without
    the support term flying costs less (no penetration term, no root force: the relative
    data cannot tell), with it more (6 x 100 log(1 + 50^2) against the ground's ~0)."""
    T, dt = 6, 1.0 / 30.0
    q = np.tile(body.reference_q(), (T, 1))
    flying = q.copy()
    t = dt * np.arange(T)
    flying[:, 2] += 0.5 + 0.05 * t - 0.5 * STANDARD_GRAVITY * t**2      # all frames 0.4-0.5 m up
    P = np.asarray(body.landmarks(q[0]))
    cols = [body.landmark_names.index(n) for n in NAMES]
    y = P[:, cols] - P[:, [cols[0]]]
    Y = ca.DM(np.tile(y.T.ravel(), (T, 1)).T)
    W = ca.DM.ones(len(NAMES), T)

    def energy(fns, poses):
        terms = sequence_energy(fns, ca.DM(poses.T), LEVEL, Y, W, ca.DM(poses.T))
        return {k: float(v) for k, v in terms.items()}

    without, with_ = relative
    ground0, fly0 = energy(without, q), energy(without, flying)
    assert fly0["root"] < 1e-9 and fly0["data"] < 1e-12 and fly0["penetration"] < 1e-6
    assert sum(fly0.values()) < sum(ground0.values())
    ground1, fly1 = energy(with_, q), energy(with_, flying)
    assert ground1["support"] == pytest.approx(T * 0.0519, abs=1e-3)
    assert fly1["support"] > T * 100.0 * math.log1p(40.0**2)
    assert sum(fly1.values()) > sum(ground1.values()) + 1000.0
