"""The single-gait fast path (issue 16 item 3): derivatives on the unexpanded graph equal the
expanded ones, and a re-solve from a stored optimum with its multipliers converges on them
without building the expanded derivatives (10 s on the KW step NLP)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ocp.hybrid import build_step_nlp
from ocp.nlp_derivatives import exact_derivatives
from problems.gaits import strategy
from problems.gaits.request import GaitRequest
from problems.gaits.step import initial_guess, step_problem

AW = GaitRequest(model="anthropomorphic", speed_kmh=4.0, step_length=0.6, method="trapezoidal", nodes=16)


def test_unexpanded_derivatives_equal_the_expanded_ones():
    problem = dataclasses.replace(step_problem(AW, AW.build_model(), AW.intervals), slope_parameter=True)
    nlp = build_step_nlp(problem)
    expanded, graph = exact_derivatives(nlp), exact_derivatives(nlp, expand=False)
    rng = np.random.default_rng(0)
    w = nlp.layout.pack(initial_guess(AW, AW.build_model(), problem)) + 0.01 * rng.standard_normal(nlp.w.shape[0])
    p = strategy.nlp_parameters(dataclasses.replace(AW, slope_deg=2.0))
    lam_g = rng.standard_normal(nlp.g.shape[0])
    for name, args in (("grad_f", (w, p)), ("jac_g", (w, p)), ("hess_lag", (w, p, 0.7, lam_g))):
        for a, b in zip(expanded[name].call(list(args)), graph[name].call(list(args))):
            a, b = np.asarray(a.full()), np.asarray(b.full())
            np.testing.assert_allclose(b, a, rtol=1e-10, atol=1e-10 * max(1.0, np.abs(a).max()), err_msg=name)


def test_fast_first_resolves_a_stored_optimum_without_the_expanded_derivatives():
    _, _, _, first = strategy.search(AW, refinements=0)
    assert first.success, first.status
    strategy._build_solver.cache_clear()
    strategy._build_nlp.cache_clear()
    _, _, _, again = strategy.search(AW, warm=first.w, warm_duals=(first.lam_g, first.lam_x), refinements=0,
                                     fast_first=True)
    assert again.success and again.iterations <= 2, (again.status, again.iterations)
    np.testing.assert_allclose(again.w, first.w, atol=1e-6)
    built = strategy._build_nlp.cache_info().currsize
    assert built == 1          # the unexpanded derivatives only
