"""ocp.fast_call.BufferedFunction: bitwise the values of a plain CasADi call (dense and
sparse outputs, several calls in a row on one buffer), fresh arrays per call, and the
refusals (sparse input, wrong number of arguments)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from dynamics.walkers import KneedWalker
from ocp.fast_call import BufferedFunction


def test_walker_right_hand_side_is_bitwise_the_plain_call():
    model = KneedWalker()
    fast = BufferedFunction(model.ode_limited)
    rng = np.random.default_rng(3)
    first = None
    for active in (np.zeros(model.n_limits), np.ones(model.n_limits)):
        for _ in range(3):
            x, p = rng.normal(size=2 * model.n_q), rng.uniform(0.0, 1.0, len(model.control_names))
            got = fast(x, p, active)
            want = model.ode_limited(x, p, active)
            for g, w in zip(got, want):
                assert g.shape == w.shape and np.array_equal(g, np.asarray(w))
            first = first if first is not None else got[0]
    assert not np.shares_memory(first, fast(x, p, active)[0])     # each call returns its own arrays


def test_sparse_output_is_scattered_and_bad_calls_are_refused():
    x = ca.SX.sym("x", 3)
    f = ca.Function("f", [x], [ca.jacobian(ca.vertcat(x[0] * x[1], ca.sin(x[2])), x), ca.sumsqr(x)])
    fast = BufferedFunction(f)
    value = np.array([0.3, -1.2, 2.0])
    jac, norm = fast(value)
    assert np.array_equal(jac, np.asarray(f(value)[0])) and jac.shape == (2, 3) and jac[1, 0] == 0.0
    assert norm.shape == (1, 1) and norm[0, 0] == float(f(value)[1])
    with pytest.raises(TypeError, match="takes 1 arguments"):
        fast(value, value)
    y = ca.SX.sym("y", ca.Sparsity.diag(2))
    with pytest.raises(ValueError, match="sparse"):
        BufferedFunction(ca.Function("g", [y], [ca.sum1(ca.sum2(y))]))
