"""problems.smooth.polish: the modified Newton step and its certificate on small symmetric
matrices, against dense linear algebra."""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from problems.smooth.polish import modified_newton


def _banded(eigen_shift: float, n: int = 40, seed: int = 0) -> sp.csc_matrix:
    rng = np.random.default_rng(seed)
    A = sp.diags([rng.normal(size=n - 2), rng.normal(size=n - 1), 3.0 + rng.random(n) + eigen_shift,
                  ], [-2, -1, 0]).toarray()
    return sp.csc_matrix(np.tril(A) + np.tril(A, -1).T)


def test_positive_definite_step_is_newton_and_certificate_is_the_decrement():
    H = _banded(3.0)
    assert np.linalg.eigvalsh(H.toarray()).min() > 0
    g = np.random.default_rng(1).normal(size=H.shape[0])
    step, only, certificate, negative, positive = modified_newton(H, g)
    assert only is step
    exact = np.linalg.solve(H.toarray(), g)
    np.testing.assert_allclose(step, -exact, rtol=1e-10, atol=1e-12)
    assert negative == 0
    assert certificate == positive
    assert abs(certificate - 0.5 * g @ exact) <= 1e-10 * abs(g @ exact)


def test_indefinite_matrix_gives_inertia_a_descent_step_and_no_certificate():
    H = _banded(-2.0)
    w = np.linalg.eigvalsh(H.toarray())
    assert (w < 0).sum() > 0
    g = np.random.default_rng(2).normal(size=H.shape[0])
    model = modified_newton(H, g)
    assert model is not None
    step, only, certificate, negative, positive = model
    assert g @ only < 0                                  # the positive pivots' part: descent too
    assert negative == int((w < 0).sum())               # Sylvester's law of inertia: the pivots' signs
    assert math.isinf(certificate) and positive > 0
    assert g @ step < 0                                  # L |D| L^T is positive definite: a descent direction
    # the step solves the modified system: its residual against H is only the flipped pivots'
    H_step = H @ step
    assert np.linalg.norm(H_step + g) > 1e-6 * np.linalg.norm(g)


def test_a_zero_leading_pivot_is_refused():
    H = sp.csc_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))
    assert modified_newton(H, np.array([1.0, 1.0])) is None
