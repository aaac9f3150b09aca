"""ocp.hybrid: one periodic step of a hybrid walker as an NLP. A tiny Anthropomorphic
Walker step is solved and its solution checked against the model's own Functions (not the
NLP's): the heel strike ends it, the reset map (toe-off, impact, relabelling) closes the
cycle, the targets hold, and with no toe-off impulse the reset conserves the angular
momentum about the new contact point (thesis (3.7)) while losing kinetic energy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from dynamics import planar
from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedWalker
from ocp.hybrid import Phase, StepProblem, build_step_nlp
from ocp.resample import resample_guess
from ocp.solve import Solver
from ocp.transcription import HermiteSimpson, Trapezoidal

INTERVALS = 16


def angular_momentum(model, x, point):
    """Whole-system angular momentum about a fixed slope-frame point, per unit mass."""
    z, zdot = (np.asarray(v).ravel() for v in model.parts_state(x))
    return float(planar.angular_momentum(model.parts, z, zdot, np.asarray(point, float)))


def guess(model, problem, length, duration, controls):
    """Legs scissoring at constant rate through a step of ``length`` m in ``duration`` s."""
    R, L = model.params.foot_radius, model.params.leg_length
    phi = brentq(lambda f: -2 * (R * f + (L - R) * np.sin(f)) - length, -1.5, 0.0)
    s = problem.method.point_times(problem.phases[0].intervals)
    X = np.zeros((len(s), 4))
    X[:, 0], X[:, 1] = -phi + 2 * phi * s, phi - 2 * phi * s
    X[:, 2], X[:, 3] = 2 * phi / duration, -2 * phi / duration
    return {"X0": X, "A0": np.zeros((len(s), 2)), "T0": [[duration]], "P": [controls]}


def solve_step(model, bounds, speed, length, method=Trapezoidal(), target_speed=True):
    problem = StepProblem(model=model, method=method, phases=(Phase((), INTERVALS),), control_bounds=bounds,
                          clearance="when_armed", target_speed=target_speed)
    nlp = build_step_nlp(problem)
    w0 = nlp.layout.pack(guess(model, problem, length, length / speed, [0.7, 0.05]))
    return problem, Solver(nlp).solve(w0, np.array([speed, length]))


@pytest.fixture(scope="module")
def aw_step():
    model = AnthropomorphicWalker()
    problem, solution = solve_step(model, {"kappa": (-20.0, 50.0), "iota": (0.0, 2.0)}, 4 / 3.6, 0.6)
    return model, problem, solution


def test_step_ends_in_a_heel_strike_and_the_reset_closes_the_cycle(aw_step):
    model, problem, sol = aw_step
    assert sol.success, sol.status
    X, P = np.asarray(sol.values["X0"]), np.asarray(sol.values["P"]).ravel()
    value, armed = (float(v) for v in model.heel_strike(X[-1]))
    assert abs(value) < 1e-8 and armed > 0
    np.testing.assert_allclose(np.asarray(model.impact(X[-1], P)).ravel(), X[0], atol=1e-8)
    shift = float(model.origin_shift(X[-1]))
    duration = float(np.asarray(sol.values["T0"]).squeeze())
    assert shift == pytest.approx(0.6, abs=1e-8)
    assert shift / duration == pytest.approx(4 / 3.6, abs=1e-8)
    assert float(np.asarray(sol.values["step_length"]).squeeze()) == pytest.approx(shift, abs=1e-12)


def test_reset_without_push_off_conserves_angular_momentum_about_the_new_contact():
    """Downhill with iota fixed at 0 the step is passive apart from the hip spring; the
    impact of the solved step conserves the angular momentum about the new contact point
    and dissipates kinetic energy."""
    model = AnthropomorphicWalker(AnthropomorphicParams(slope=-0.02))
    _, sol = solve_step(model, {"kappa": (-20.0, 50.0), "iota": (0.0, 0.0)}, 1.0, 0.3, target_speed=False)
    assert sol.success, sol.status
    X, P = np.asarray(sol.values["X0"]), np.asarray(sol.values["P"]).ravel()
    x_minus, x_plus = X[-1], np.asarray(model.impact(X[-1], P)).ravel()
    contact = np.asarray(model.points(x_minus))[:, model.point_names.index("swing_contact")]
    shifted = contact - np.array([float(model.origin_shift(x_minus)), 0.0])
    before, after = angular_momentum(model, x_minus, contact), angular_momentum(model, x_plus, shifted)
    assert after == pytest.approx(before, rel=1e-9, abs=1e-12)
    kinetic = lambda x: float(model.energy(x, P)[0])  # noqa: E731
    assert kinetic(x_plus) < kinetic(x_minus)


def test_resampled_guess_keeps_the_solution(aw_step):
    """A trapezoidal solution resampled onto Hermite-Simpson points of twice as many
    intervals: states at the shared nodes unchanged, durations and controls carried over."""
    model, problem, sol = aw_step
    target = StepProblem(model=model, method=HermiteSimpson(), phases=(Phase((), 2 * INTERVALS),),
                         control_bounds=problem.control_bounds, clearance="when_armed")
    g = resample_guess(problem, sol.values, target)
    X = np.asarray(sol.values["X0"])
    assert g["X0"].shape == (HermiteSimpson().n_points(2 * INTERVALS), 4)
    np.testing.assert_allclose(g["X0"][::4], X, atol=1e-12)
    np.testing.assert_array_equal(g["T0"], sol.values["T0"])
    np.testing.assert_array_equal(g["P"], sol.values["P"])
    nlp = build_step_nlp(target)
    assert nlp.layout.pack(g).shape == (nlp.layout.size,)


@pytest.mark.parametrize("change, message", [
    (dict(phases=()), "at least one phase"),
    (dict(phases=(Phase((True,), 4),)), "limit modes"),
    (dict(control_bounds={"kappa": (0.0, 1.0)}), "missing"),
    (dict(control_bounds={"kappa": (1.0, 0.0), "iota": (0.0, 1.0)}), "lower bound"),
    (dict(duration_bounds=(0.0, 1.0)), "duration bounds"),
    (dict(torque_weights={"knee": 1.0}), "unknown torque"),
    (dict(clearance="sometimes"), "clearance"),
])
def test_bad_problems_are_rejected(change, message):
    spec = dict(model=AnthropomorphicWalker(), method=Trapezoidal(), phases=(Phase((), 4),),
                control_bounds={"kappa": (0.0, 1.0), "iota": (0.0, 1.0)})
    with pytest.raises(ValueError, match=message):
        StepProblem(**{**spec, **change})


def test_phase_needs_two_intervals_and_kneed_phases_need_both_knees():
    with pytest.raises(ValueError, match=">= 2 intervals"):
        Phase((False, False), 1)
    kw = KneedWalker()
    bounds = {c: (0.0, 1.0) for c in kw.control_names}
    with pytest.raises(ValueError, match="2 limit modes"):
        StepProblem(model=kw, method=Trapezoidal(), phases=(Phase((), 4),), control_bounds=bounds)
