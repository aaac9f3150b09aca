"""ocp.slope_gravity and the slope as an NLP parameter: the walker's equations of motion
on a slope gamma equal the level model's minus the gravity change, for the Kneed and the
Anthropomorphic Walker, and a step NLP with ``slope_parameter`` evaluates to exactly the
NLP built on the model of that slope; solvers sharing ``ocp.nlp_derivatives`` reach the
same optimum as one that derives its own."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedParams, KneedWalker
from ocp.hybrid import Phase, StepProblem, build_step_nlp, parameter_names
from ocp.nlp_derivatives import exact_derivatives
from ocp.slope_gravity import gravity_change
from ocp.solve import Solver, SolverOptions
from ocp.transcription import Radau, Trapezoidal

SLOPES = (math.radians(-4.3), math.radians(2.15), 0.3)


@pytest.mark.parametrize("walker, params", [(KneedWalker, KneedParams), (AnthropomorphicWalker, AnthropomorphicParams)])
def test_tilted_residual_equals_the_model_on_that_slope(walker, params):
    level = walker(params(slope=0.0))
    change = gravity_change(level)
    rng = np.random.default_rng(3)
    n_q, n_p, n_l = level.n_q, len(level.control_names), level.n_limits
    for slope in SLOPES:
        tilted = walker(params(slope=slope))
        for _ in range(3):
            x, a = rng.normal(size=2 * n_q), rng.normal(size=n_q)
            p, w = rng.uniform(0, 1, n_p), rng.uniform(0, 1, n_l)
            want = np.asarray(tilted.dynamics_residual(x, a, p, w)).ravel()
            got = np.asarray(level.dynamics_residual(x, a, p, w)).ravel() - np.asarray(change(x, slope)).ravel()
            assert np.max(np.abs(got - want)) < 1e-12 * max(1.0, np.max(np.abs(want)))
        # and it is a real change: the slopes differ in their residuals
        assert np.max(np.abs(np.asarray(change(x, slope)))) > 1e-3


def _kw_problem(model, **extra):
    bounds = {c: (0.0, 1.0) for c in model.control_names}
    phases = (Phase((True, False), 4), Phase((True, True), 2), Phase((False, True), 2))
    return StepProblem(model=model, method=Radau(3), phases=phases, control_bounds=bounds,
                       torque_weights={"hip": 0.1}, impulse_weight=0.6, **extra)


def test_slope_parametric_nlp_is_the_nlp_on_that_slope():
    import casadi as ca

    level = KneedWalker(KneedParams(slope=0.0))
    parametric = build_step_nlp(_kw_problem(level, slope_parameter=True))
    assert parameter_names(_kw_problem(level, slope_parameter=True)) == ("speed", "step_length", "slope")
    fg = ca.Function("fg", [parametric.w, parametric.parameters], [parametric.f, parametric.g])
    rng = np.random.default_rng(5)
    for slope in SLOPES:
        fixed = build_step_nlp(_kw_problem(KneedWalker(KneedParams(slope=slope))))
        fixed_fg = ca.Function("fg", [fixed.w, fixed.parameters], [fixed.f, fixed.g])
        assert fixed.layout.size == parametric.layout.size
        np.testing.assert_array_equal(fixed.lbg, parametric.lbg)
        w = rng.normal(size=fixed.layout.size)
        f1, g1 = (np.asarray(v).ravel() for v in fixed_fg(w, [1.2, 0.6]))
        f2, g2 = (np.asarray(v).ravel() for v in fg(w, [1.2, 0.6, slope]))
        np.testing.assert_allclose(f2, f1, rtol=1e-12)
        np.testing.assert_allclose(g2, g1, rtol=1e-12, atol=1e-12 * np.max(np.abs(g1)))


def test_shared_derivatives_reach_the_same_optimum():
    """A tiny Anthropomorphic Walker step (trapezoidal, 16 intervals) solved by a solver
    that derives its own derivatives and by one given ``exact_derivatives``."""
    model = AnthropomorphicWalker()
    problem = StepProblem(model=model, method=Trapezoidal(), phases=(Phase((), 16),),
                          control_bounds={"kappa": (-20.0, 50.0), "iota": (0.0, 2.0)}, clearance="when_armed")
    nlp = build_step_nlp(dataclasses.replace(problem, slope_parameter=True))
    R, L = model.params.foot_radius, model.params.leg_length
    phi = brentq(lambda f: -2 * (R * f + (L - R) * np.sin(f)) - 0.6, -1.5, 0.0)
    s, duration = np.linspace(0, 1, 17), 0.6 / (4 / 3.6)
    X = np.zeros((17, 4))
    X[:, 0], X[:, 1] = -phi + 2 * phi * s, phi - 2 * phi * s
    X[:, 2], X[:, 3] = 2 * phi / duration, -2 * phi / duration
    guess = nlp.layout.pack({"X0": X, "A0": np.zeros((17, 2)), "T0": [[duration]], "P": [[0.7, 0.05]]})
    parameters = np.array([4 / 3.6, 0.6, 0.0])
    own = Solver(nlp, SolverOptions(), expand=True).solve(guess, parameters)
    shared = Solver(nlp, SolverOptions(), expand=True, derivatives=exact_derivatives(nlp)).solve(guess, parameters)
    assert own.success and shared.success, (own.status, shared.status)
    assert abs(own.cost - shared.cost) < 1e-9
    np.testing.assert_allclose(shared.w, own.w, atol=1e-7)
