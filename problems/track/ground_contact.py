"""The ground-contact term of the kinematic prior's tracker: the lowest sole point of each
particle's body lies on the ground plane z = 0 (world frame, m, z up).

A walker particle stands on its stance foot by construction; the kinematic prior's body
floats (its pelvis height is a random walk), and in a monocular view its depth is then set
only by its image size, to ~1 % of the camera distance (8 cm at 8 m). Walking people
always have a foot on the ground, and with a calibrated camera a foot pixel on the known
ground plane fixes the depth. So the kinematic tracker multiplies the image likelihood by
N(min_j z_j; 0, ``sigma_m``^2) over the sole points (heels, balls, toes) of the body: a
soft constraint (``GROUND_SIGMA_M`` = 3 cm: the tracker's sole is a line, a shoe has
thickness and markers sit 2-5 cm above the floor). It is part of the tracker's model
(a pseudo-observation of every frame), not of the motion prior.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from problems.track.interfaces import Likelihood

GROUND_SIGMA_M = 0.03
SOLE_SUFFIXES = ("heel", "mtp", "toe")


@dataclass(frozen=True)
class GroundContact:
    """``likelihood`` times the Gaussian ground-contact term (module doc)."""

    likelihood: Likelihood
    sigma_m: float = GROUND_SIGMA_M

    @property
    def n_frames(self) -> int:
        return self.likelihood.n_frames

    def log_likelihood(self, frame: int, joints: np.ndarray, names: Sequence[str],
                       previous: np.ndarray | None = None) -> np.ndarray:
        """(N,) inner log-likelihood + log N(lowest sole height; 0, sigma^2) (m)."""
        soles = [j for j, n in enumerate(names) if n[2:] in SOLE_SUFFIXES]
        inner = np.asarray(self.likelihood.log_likelihood(frame, joints, names, previous=previous), dtype=float)
        if not soles:
            return inner
        z = np.min(np.asarray(joints)[:, soles, 2], axis=1)
        return inner - 0.5 * (z / self.sigma_m) ** 2 - np.log(self.sigma_m * np.sqrt(2 * np.pi))

    def residuals(self, frame: int, joints: np.ndarray, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """The inner likelihood's (e, w) (``KeypointLikelihood.residuals``) and the lowest sole
        height / sigma with weight 1 (a Gaussian term)."""
        e, w = self.likelihood.residuals(frame, joints, names)
        soles = [j for j, n in enumerate(names) if n[2:] in SOLE_SUFFIXES]
        if not soles:
            return e, w
        z = np.min(np.asarray(joints)[:, soles, 2], axis=1, keepdims=True) / self.sigma_m
        return np.concatenate([e, z], axis=1), np.concatenate([w, np.ones_like(z)], axis=1)
