"""Shared test data of the smoother's stage tests (Hessian and foot terms)."""
from __future__ import annotations

from typing import Callable

import numpy as np
import pytest


def _window_case(stage, body, theta: np.ndarray, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(x, p) of ``stage``: a random pose sequence of stage.T frames walking 4 cm per frame
    with the pelvis 10-14 cm low, so the feet are in the ground and contact forces act;
    observations of the stage's joints 0.3 m scattered, confidences 0.5-1, pose-prior targets
    0.1 off the poses."""
    T = stage.T
    rng = np.random.default_rng(seed)
    q = np.tile(body.reference_q(), (T, 1)) + 0.05 * rng.standard_normal((T, body.n_q))
    q[:, 0] += 0.04 * np.arange(T)
    q[:, 2] -= 0.1 + 0.01 * np.arange(T)
    x = stage.pack(q, theta)
    qbar = q + 0.1 * rng.standard_normal(q.shape)
    J = len(stage.names)
    p = stage.parameters(0.3 * rng.standard_normal((T, J, 3)), rng.uniform(0.5, 1, (T, J)), qbar)
    return x, p


@pytest.fixture(scope="session")
def window_case() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """The function (stage, body, theta, seed=0) -> (x, p) of a random contact case."""
    return _window_case
