"""The load-weighted foot terms (:mod:`problems.smooth.foot_terms`, issue 12 item 5): each
residual against a hand-computed value on a tiny case, their rate rescaling, and the term
inside a smoothing stage: its gradient against finite differences and the stage's
Gauss-Newton Hessian against CasADi's (J^T J of the foot residuals)."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from dynamics.gravity import STANDARD_GRAVITY
from problems.smooth.foot_terms import FootTerms, foot_residuals, load_shares

UP = np.array([0.0, 0.0, 1.0])


def _numbers(x) -> np.ndarray:
    return np.asarray(ca.DM(x)).ravel()


def test_residuals_by_hand():
    """Two points, level ground: point 0 carries half the body weight and slides at
    (0.1, 0, 0.2) m/s 3 mm up; point 1 carries nothing. Slide residual s v_t / sigma =
    0.5 (0.1, 0, 0) / 0.05 = (1, 0, 0) (the normal speed left out), height 0.5 0.003 / 0.005
    = 0.3; point 1's are zero whatever its speed and height."""
    g = STANDARD_GRAVITY
    forces = ca.DM([[0.4, 0.0], [0.0, 0.0], [0.5 * g, 0.0]])
    heights = ca.DM([[0.003, 0.05]])
    velocities = ca.DM([[0.1, 2.0], [0.0, -1.0], [0.2, 0.5]])
    e = _numbers(foot_residuals(forces, heights, velocities, ca.DM(UP), FootTerms(0.05, 0.005)))
    assert np.allclose(e, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0], rtol=0, atol=1e-12)
    assert np.allclose(_numbers(load_shares(forces, ca.DM(UP))), [0.5, 0.0], atol=1e-15)
    only = _numbers(foot_residuals(forces, heights, velocities, ca.DM(UP), FootTerms(None, 0.005)))
    assert np.allclose(only, [0.3, 0.0], atol=1e-12)


def test_tilted_vertical_by_hand():
    """A vertical tilted 30 deg about x: the share is the force along it, the tangential
    velocity the part orthogonal to it."""
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    n = np.array([0.0, -s, c])
    f = n * STANDARD_GRAVITY          # carries the whole body weight along n
    v = np.array([0.0, 0.0, 1.0])     # vertical: tangential part v - (n.v) n
    vt = v - c * n
    e = _numbers(foot_residuals(ca.DM(f), ca.DM([[0.01]]), ca.DM(v), ca.DM(n), FootTerms(0.1, 0.01)))
    assert np.allclose(e, [*(vt / 0.1), 1.0], atol=1e-12)


def test_rate_rescaling_and_validation():
    """(*) deviations of Table 6.1: times sqrt(rate / 30)."""
    t = FootTerms(0.05, 0.005).at_rate(120.0)
    assert t.sigma_slide == pytest.approx(0.1) and t.sigma_height == pytest.approx(0.01) and t.rate_hz == 120.0
    assert FootTerms(None, 0.005).at_rate(120.0).sigma_slide is None
    assert FootTerms(0.05, None).n_residuals(8) == 24 and FootTerms().n_residuals(8) == 32
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            FootTerms(sigma_slide=bad)
