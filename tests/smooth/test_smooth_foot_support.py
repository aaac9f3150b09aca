"""The support term weighed by its lowest point's speed (``Weights.support_speed``, the
smoother's default on pelvis-relative tracks; :func:`problems.smooth.energy.gated_support_term`):
its value by hand, that it sits in the two-frame Function and is reported as ``support``, that
a frame whose lowest sole swings at 3 m/s keeps a tenth of it, and that a flight whose soles do
not swing (the relative track's failure the support term is there for) still costs it all."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from dynamics.gravity import STANDARD_GRAVITY
from problems.smooth.energy import build_energy, gated_support_term, sequence_energy, support_term
from problems.smooth.smoother import SmoothOptions
from problems.smooth.weights import SUPPORT_SPEED, SUPPORT_WEIGHT, Weights

UP = np.array([0.0, 0.0, 1.0])
LEVEL = np.array([0.0, 0.0, 0.0, 0.0, 0.0, *np.log([10.0, 2.0, 3.0])])
NAMES = ("pelvis", "l_knee", "r_toe")
SOLES = ("l_foot", "r_foot")
DT = 1.0 / 30.0


@pytest.fixture(scope="module")
def body() -> Body3D:
    return Body3D(BodyParams(1.7, 70.0, "male"))


@pytest.fixture(scope="module")
def energies(body):
    """(ungated, gated) energies of a pelvis-relative track at 30 Hz, support weight 100."""
    w = replace(Weights(), a_support=SUPPORT_WEIGHT)
    return tuple(build_energy(body, NAMES, UP, 30.0, replace(w, support_speed=v), root_relative=True,
                              contact_segments=SOLES) for v in (None, SUPPORT_SPEED))


def test_gated_support_by_hand():
    """Two points 1 and 5 cm up moving at 2 and 0 m/s: the soft minimum's weights are
    softmax(-d / 2 mm) = (1, e^-20), so v^2 = 4 and the term is support_term / (1 + 4 / v0^2)."""
    d, v2, a, s, tau, v0 = np.array([0.01, 0.05]), np.array([4.0, 0.0]), 100.0, 0.01, 0.002, 1.0
    w = np.exp(-d / tau) / np.exp(-d / tau).sum()
    h = -tau * math.log(np.exp(-d / tau).sum())
    h_plus = 0.5 * (h + math.sqrt(h * h + tau * tau))
    expected = a * math.log1p(h_plus**2 / s**2) / (1 + float(w @ v2) / v0**2)
    got = float(gated_support_term(ca.DM(d).T, ca.DM(v2).T, a, s, tau, v0))
    assert got == pytest.approx(expected, rel=1e-12)
    assert got == pytest.approx(float(support_term(ca.DM(d).T, a, s, tau)) / 5.0, rel=1e-7)


def test_a_swinging_lowest_sole_keeps_a_tenth_of_the_term(body, energies):
    """The body 5 cm up moving 3 m/s horizontally from frame t to t+1: the gated term (in
    ``pair``, none in ``frame``) is the ungated frame term / (1 + 3^2 / 1^2); standing still it is
    the whole term; the slide term beside it is the ungated energy's."""
    ungated, gated = energies
    q0 = body.reference_q()
    q0[2] += 0.05
    q1 = q0.copy()
    q1[0] += 3.0 * DT
    none = np.zeros((3, 3)), np.zeros(3)
    whole = float(ungated.frame(q0, LEVEL, *none)[4])
    assert whole > 100.0 and float(gated.frame(q0, LEVEL, *none)[4]) == 0.0
    assert float(gated.support_pair(q0, q1, LEVEL)) == pytest.approx(whole / 10.0, rel=1e-6)
    assert float(gated.support_pair(q0, q0, LEVEL)) == pytest.approx(whole, rel=1e-9)
    slide = float(ungated.pair(q0, q1, LEVEL))
    assert float(gated.pair(q0, q1, LEVEL)) == pytest.approx(slide + whole / 10.0, rel=1e-9)
    assert ungated.support_pair is None


def test_a_flight_whose_soles_do_not_swing_still_costs_the_term(body, energies):
    """Six frames of a body standing still, observed relative to the pelvis, on the ground or on
    a ballistic parabola 0.4-0.5 m up (the relative data cannot tell them apart): with the gated
    term the flight still costs about 5 frames x 100 log(1 + 45^2) (the soles do not move
    sideways) and more than the ground; the reported terms sum to the energy either way."""
    T = 6
    q = np.tile(body.reference_q(), (T, 1))
    flying = q.copy()
    t = DT * np.arange(T)
    flying[:, 2] += 0.5 + 0.05 * t - 0.5 * STANDARD_GRAVITY * t**2
    P = np.asarray(body.landmarks(q[0]))
    cols = [body.landmark_names.index(n) for n in NAMES]
    Y = ca.DM(np.tile((P[:, cols] - P[:, [cols[0]]]).T.ravel(), (T, 1)).T)
    W = ca.DM.ones(len(NAMES), T)

    def energy(fns, poses):
        return {k: float(v) for k, v in sequence_energy(fns, ca.DM(poses.T), LEVEL, Y, W, ca.DM(poses.T)).items()}

    ungated, gated = energies
    ground, fly = energy(gated, q), energy(gated, flying)
    assert fly["support"] > (T - 1) * 100.0 * math.log1p(40.0**2)
    assert sum(fly.values()) > sum(ground.values()) + 1000.0
    plain = energy(ungated, flying)
    assert fly["slide"] == pytest.approx(plain["slide"], rel=1e-9, abs=1e-12)
    last = float(ungated.frame(flying[-1], LEVEL, np.zeros((3, 3)), np.zeros(3))[4])
    assert fly["support"] == pytest.approx(plain["support"] - last, rel=1e-9)   # frames 0 .. T-2 only


def test_support_speed_default_and_validation():
    assert SmoothOptions().weights.support_speed == SUPPORT_SPEED == 1.0
    assert Weights().support_speed is None
    for bad in (0.0, -1.0, math.inf):
        with pytest.raises(ValueError):
            Weights(support_speed=bad)
    assert Weights(support_speed=2.0).at_rate(120.0).support_speed == 2.0


def test_the_stage_assembles_the_gated_term(body, window_case):
    """The value and gradient a gated pelvis-relative stage gives IPOPT (from the per-window
    blocks it shares with its Hessian, :mod:`problems.smooth.blocks`) against CasADi's reverse
    mode of the whole reported energy, on a random walking case lifted so that the soles are
    1-5 cm up (the support term nonzero; it sits in the ``pair`` blocks)."""
    from problems.smooth.stage import Stage
    weights = replace(Weights(), a_support=SUPPORT_WEIGHT, support_speed=SUPPORT_SPEED)
    stage = Stage(body, ("pelvis", "l_knee", "r_ankle", "l_toe"), UP, 5, 30.0, weights, root_relative=True,
                  contact_segments=SOLES, threads=1, certify=False, polish=None)
    theta = np.array([0.02, -0.01, 0.0, 0.01, 0.02, 2.3, 0.7, 0.7])
    x, p = window_case(stage, body, theta, seed=5)
    q = x[: stage.T * body.n_q].reshape(stage.T, body.n_q).copy()
    q[:, 2] += 0.15                       # the case's feet 10-14 cm in the ground -> 1-5 cm up
    x = stage.pack(q, theta)
    xs, ps = ca.MX.sym("x", stage.n_x), ca.MX.sym("p", stage.n_p)
    terms = sequence_energy(stage.fns, *stage._split(xs, ps))
    f = sum(terms.values())
    support, value, gradient = (np.asarray(v).ravel() for v in ca.Function(
        "g", [xs, ps], [terms["support"], f, ca.gradient(f, xs)])(x, p))
    assert support[0] > 1.0
    f_stage, g_stage = stage.value_and_gradient(x, p)
    assert f_stage == pytest.approx(float(value[0]), rel=1e-13)
    assert np.abs(g_stage - gradient).max() <= 1e-12 * np.abs(gradient).max()
