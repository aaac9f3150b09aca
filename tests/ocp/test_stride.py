"""ocp.stride: the stride map, its fixed points and their Floquet multipliers.

Garcia's simplest walker (SPEC section 2 limit case) has a known stable fixed point; the
stride map's Jacobian has the flow direction as a null vector (starting later on the same
orbit reaches the same post-impact state); the chord-Newton polish returns to the fixed
point from a perturbed start and never makes a state worse; held knee limits give the
constraint rows of the smooth subspace.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedWalker
from ocp.stride import NoHeelStrike, find_limit_cycle, held_limit_rows, polish_fixed_point, stride, stride_jacobian

GARCIA = AnthropomorphicParams(foot_radius=0.0, leg_com=0.0, leg_mass=1e-7, leg_inertia=0.0, torso_inertia=0.0,
                               torso_mass=1.0, slope=-0.009, gravity=1.0)


@pytest.fixture(scope="module")
def garcia():
    model = AnthropomorphicWalker(GARCIA)
    return model, find_limit_cycle(model, np.array([0.2, -0.2, -0.2, -0.02]), np.zeros(2), t_max=20.0)


def test_garcia_simplest_walker_limit_cycle(garcia):
    """Dimensionless (g = L = 1) on a 0.009 rad downhill slope, R = C = 0, ml -> 0,
    Il = It = 0: Garcia et al. (1998) report the stable fixed point theta = 0.2003,
    dtheta = -0.1998 and step period 3.8825."""
    _, cycle = garcia
    assert cycle.residual < 1e-10
    assert cycle.x0[0] == pytest.approx(0.2003, abs=1e-3)
    assert cycle.x0[2] == pytest.approx(-0.1998, abs=1e-3)
    assert cycle.stride.period == pytest.approx(3.8825, abs=1e-3)
    assert cycle.stable
    # the flow direction gives one multiplier ~0; Garcia's oscillatory pair is -0.19 +- 0.56i
    pair = cycle.multipliers[:2]
    assert np.allclose(np.abs(pair), 0.589, atol=0.01)


def test_flow_direction_is_a_null_vector_of_the_stride_jacobian(garcia):
    model, cycle = garcia
    x0 = cycle.x0
    flow = np.asarray(model.ode(x0, np.zeros(2))).ravel()
    J = stride_jacobian(model, x0, np.zeros(2), t_max=20.0)
    assert np.linalg.norm(J @ flow) < 1e-5 * np.linalg.norm(J) * np.linalg.norm(flow)
    # and the fixed point maps to itself
    np.testing.assert_allclose(stride(model, x0, np.zeros(2), t_max=20.0).x_plus, x0, atol=1e-10)


def test_polish_returns_to_the_fixed_point_and_never_worsens(garcia):
    model, cycle = garcia
    start = cycle.x0 + np.array([2e-4, -1e-4, 3e-4, 0.0])
    error0 = np.max(np.abs(stride(model, start, np.zeros(2), t_max=20.0).x_plus - start))
    x, s, _, iterations = polish_fixed_point(model, start, np.zeros(2), t_max=20.0)
    error = np.max(np.abs(s.x_plus - x))
    assert error <= error0 and error < 1e-9 and iterations >= 1
    np.testing.assert_allclose(x, cycle.x0, atol=1e-7)


def test_held_limit_rows_are_the_locked_knees():
    """A Kneed Walker state with the stance knee straight and not moving into it holds that
    limit (two rows: pose and velocity along its normal); a bent knee holds nothing."""
    model = KneedWalker()
    locked = np.array([0.0, 0.2, 0.2, -0.2, -0.4, 0.0, -1.0, -1.0, 0.8, 1.2])
    rows = held_limit_rows(model, locked)
    a = model.limit_rows[0]
    assert rows.shape == (2, 10)
    np.testing.assert_allclose(rows[0], np.concatenate([a, np.zeros(5)]))
    np.testing.assert_allclose(rows[1], np.concatenate([np.zeros(5), a]))
    bent = locked.copy()
    bent[2] = 0.1
    assert held_limit_rows(model, bent).shape == (0, 10)


def test_no_heel_strike_within_the_horizon_is_an_error(garcia):
    model, cycle = garcia
    with pytest.raises(NoHeelStrike, match="no heel strike within 0.5 s"):
        stride(model, cycle.x0, np.zeros(2), t_max=0.5)
