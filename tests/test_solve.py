"""ocp.solve: the dense exact Hessian option gives IPOPT the same matrix as nlpsol's own."""

from __future__ import annotations

import casadi as ca
import numpy as np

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
