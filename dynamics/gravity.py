"""Gravity: the one home of the standard gravitational acceleration and the gravity vector
of a recording's nominal up direction."""

from __future__ import annotations

import numpy as np

STANDARD_GRAVITY = 9.81
"""Gravitational acceleration g (m/s^2) used everywhere in the package (the thesis' value)."""


def gravity_vector(up: np.ndarray, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """Gravitational acceleration (m/s^2, same frame as ``up``): ``-g`` along the unit ``up``."""
    up = np.asarray(up, float)
    return -g * up / np.linalg.norm(up)
