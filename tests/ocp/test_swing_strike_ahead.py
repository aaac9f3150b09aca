"""``StepProblem.swing_strike_ahead``: the swing-knee strike happens with the swing foot
ahead of the stance foot (after the legs pass); the row is checked against the foot
positions computed independently from the Kneed Walker's geometry."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from ocp.hybrid import ARMED_RAMP, build_step_nlp
from problems.gaits.request import GaitRequest
from problems.gaits.step import initial_guess, step_problem

KIND = "swing-knee strike after the legs pass"


@pytest.fixture(scope="module")
def strike_release():
    request = GaitRequest(model="kneed", speed_kmh=5, step_length=0.6, method="radau5", nodes=12,
                          knee_sequence="strike-release")
    model = request.build_model()
    return request, model, step_problem(request, model, 12)


def _feet_x(params, x: np.ndarray) -> tuple[float, float]:
    """Slope-frame x (m) of the stance and the swing foot centre from the walker's geometry
    (circular feet rolling, centre (l_S - R) below the knee along the shank rotated by e)."""
    R, e, lT, lS = params.foot_radius, params.foot_eccentricity, params.thigh_length, params.shank_length
    stance = -R * x[2]
    hip = stance - (lS - R) * np.sin(x[2] + e) - lT * np.sin(x[1])
    swing = hip + lT * np.sin(x[3]) + (lS - R) * np.sin(x[4] + e)
    return stance, swing


def test_strike_row_is_the_swing_foot_lead_minus_the_distance(strike_release):
    request, model, problem = strike_release
    ahead = 0.03
    plain_kinds, kinds = [], []
    plain = build_step_nlp(problem, plain_kinds)
    nlp = build_step_nlp(dataclasses.replace(problem, swing_strike_ahead=ahead), kinds)
    rows = [i for i, k in enumerate(kinds) if k == KIND]
    # strike-release strikes the swing knee once (phase 0 -> 1): one row, an inequality >= 0
    assert len(rows) == 1 and len(kinds) == len(plain_kinds) + 1
    assert nlp.lbg[rows[0]] == 0.0 and nlp.ubg[rows[0]] == np.inf
    guess = initial_guess(request, model, problem)
    w = nlp.layout.pack(guess)
    w += 1e-3 * np.random.default_rng(0).standard_normal(w.size)       # any point, not only the guess
    g = np.asarray(ca.Function("g", [nlp.w, nlp.parameters], [nlp.g])(w, [5 / 3.6, 0.6])).ravel()
    x_strike = nlp.layout.unpack(w)["X0"][-1]
    stance, swing = _feet_x(model.params, x_strike)
    assert g[rows[0]] == pytest.approx(swing - stance - ahead, abs=1e-12)


def test_free_sequence_has_no_strike_row_and_bad_values_are_rejected(strike_release):
    request, model, problem = strike_release
    free = step_problem(dataclasses.replace(request, knee_sequence="free"), model, 12)
    kinds: list[str] = []
    build_step_nlp(dataclasses.replace(free, swing_strike_ahead=0.03), kinds)
    assert KIND not in kinds
    with pytest.raises(ValueError, match="swing_strike_ahead"):
        dataclasses.replace(problem, swing_strike_ahead=-0.01)


def test_passing_clearance_lifts_the_bound_within_the_band(strike_release):
    """Clearance rows of ``passing_clearance`` c = the plain rows minus c where the swing foot
    is within d of the stance foot, ramped out over ARMED_RAMP beyond, 0 far from it."""
    request, model, problem = strike_release
    d, c = 0.03, 0.001
    plain_kinds, kinds = [], []
    plain = build_step_nlp(dataclasses.replace(problem, swing_strike_ahead=d), plain_kinds)
    nlp = build_step_nlp(dataclasses.replace(problem, swing_strike_ahead=d, passing_clearance=c), kinds)
    assert kinds == plain_kinds
    rows = np.array([k == "swing-foot clearance" for k in kinds])
    guess = initial_guess(request, model, problem)
    w = nlp.layout.pack(guess)
    values = [np.asarray(ca.Function("g", [n.w, n.parameters], [n.g])(w, [5 / 3.6, 0.6])).ravel()[rows]
              for n in (plain, nlp)]
    states = np.vstack([nlp.layout.unpack(w)[f"X{i}"] for i in range(len(problem.phases))])[1:-1]
    lead = np.array([np.subtract(*_feet_x(model.params, x)[::-1]) for x in states])
    weight = np.clip((d + ARMED_RAMP - np.abs(lead)) / ARMED_RAMP, 0.0, 1.0)
    assert (weight == 1).any() and (weight == 0).any()            # the guess passes through the band
    np.testing.assert_allclose(values[0] - values[1], c * weight, atol=1e-12)
    with pytest.raises(ValueError, match="passing_clearance"):
        dataclasses.replace(problem, passing_clearance=c)          # needs swing_strike_ahead
