"""ocp.solve: the dense exact Hessian options give IPOPT the same matrix as nlpsol's own;
the iteration trace."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp.layout import Layout
from ocp.solve import NLP, Solver


def test_dense_hessian_takes_the_same_iterates():
    """Rosenbrock inside a disc: identical iteration count and solution either way."""
    layout = Layout()
    layout.add("x", (1, 2), lower=-5.0, upper=5.0)
    w, v = layout.symbols()
    x = v["x"].T
    f = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    nlp = NLP(layout, w, ca.MX.sym("p", 0), f, x[0] ** 2 + x[1] ** 2, np.array([0.0]), np.array([1.5]), {})
    guess = np.array([-1.2, 1.0])
    own, dense = Solver(nlp).solve(guess), Solver(nlp, dense_hessian=True).solve(guess)
    assert own.success and dense.success
    assert own.iterations == dense.iterations
    assert np.allclose(own.w, dense.w, atol=1e-12)
    assert dense.w @ dense.w <= 1.5 + 1e-9


def test_trace_records_every_iterate():
    """The trace holds one (time, objective) row per iterate, from the guess to the
    solution, and recording it does not change the iterates."""
    layout = Layout()
    layout.add("x", (1, 2), lower=-5.0, upper=5.0)
    w, v = layout.symbols()
    x = v["x"].T
    f = (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    nlp = NLP.unconstrained(layout, w, ca.MX.sym("p", 0), f)
    guess = np.array([-1.2, 1.0])
    own = Solver(nlp).solve(guess)
    traced = Solver(nlp, dense_hessian=True, record_trace=True).solve(guess)
    assert own.success and traced.success
    assert own.iterations == traced.iterations
    assert np.allclose(own.w, traced.w, atol=1e-12)
    assert traced.trace.shape == (traced.iterations + 1, 2)
    assert np.all(np.diff(traced.trace[:, 0]) >= 0)
    assert traced.trace[-1, 1] == traced.cost
    assert traced.trace[0, 1] == (1 - guess[0]) ** 2 + 100 * (guess[1] - guess[0] ** 2) ** 2
    assert own.trace.shape == (0, 2)


def test_solutions_pickle():
    """A solution survives pickling (it travels back from worker processes)."""
    import pickle

    layout = Layout()
    layout.add("x", (1, 2), lower=-5.0, upper=5.0)
    w, v = layout.symbols()
    x = v["x"].T
    nlp = NLP.unconstrained(layout, w, ca.MX.sym("p", 0), (x[0] - 1) ** 2 + (x[1] + 2) ** 2, {"sum": x[0] + x[1]})
    solution = Solver(nlp).solve(np.zeros(2))
    copy = pickle.loads(pickle.dumps(solution))
    assert copy.status == solution.status and np.array_equal(copy.w, solution.w)
    assert set(copy.values) == set(solution.values) and np.array_equal(copy.values["sum"], solution.values["sum"])
    with pytest.raises(TypeError):
        copy.values["sum"] = 0.0  # still read-only
