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
SLIDE_SIGMA_M_S = 0.6
"""sd (m/s) of the horizontal speed of the lowest sole point (the planted foot's contact),
the second term (``slide_sigma_m_s``): a stance foot does not slide, which ties the body's
depth frame to frame over a stance (each frame's foot pixel alone fixes it to ~8 cm per px);
0.6 m/s (2 cm per 30-Hz frame) leaves room for the roll from heel to toe and the switch
of the lowest point between the feet at heel strike. None: no such term."""


@dataclass(frozen=True)
class GroundContact:
    """``likelihood`` times the Gaussian ground-contact terms (module doc)."""

    likelihood: Likelihood
    sigma_m: float = GROUND_SIGMA_M
    slide_sigma_m_s: float | None = SLIDE_SIGMA_M_S

    def _slide(self, joints: np.ndarray, previous: np.ndarray | None, soles: list[int]) -> np.ndarray:
        """(N, 2) horizontal displacement since the previous frame of each particle's lowest
        sole point, / (slide sd x frame time); (N, 0) without previous joints or the term."""
        if previous is None or self.slide_sigma_m_s is None:
            return np.zeros((len(joints), 0))
        z = np.asarray(joints)[:, soles, 2]
        low = np.asarray(soles)[np.argmin(z, axis=1)]
        rows = np.arange(len(joints))
        moved = np.asarray(joints)[rows, low, :2] - np.asarray(previous)[rows, low, :2]
        return moved * (getattr(self.likelihood, "fps", 30.0) / self.slide_sigma_m_s)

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
        slide = self._slide(joints, previous, soles)
        return inner - 0.5 * (z / self.sigma_m) ** 2 - np.log(self.sigma_m * np.sqrt(2 * np.pi)) - 0.5 * np.sum(
            slide * slide, axis=1)

    def residuals(self, frame: int, joints: np.ndarray, names: Sequence[str],
                  previous: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The inner likelihood's (e, w) (``KeypointLikelihood.residuals``), the lowest sole
        height / sigma and the sliding terms, these with weight 1 (Gaussian terms)."""
        e, w = self.likelihood.residuals(frame, joints, names)
        soles = [j for j, n in enumerate(names) if n[2:] in SOLE_SUFFIXES]
        if not soles:
            return e, w
        z = np.min(np.asarray(joints)[:, soles, 2], axis=1, keepdims=True) / self.sigma_m
        extra = np.concatenate([z, self._slide(joints, previous, soles)], axis=1)
        return np.concatenate([e, extra], axis=1), np.concatenate([w, np.ones_like(extra)], axis=1)
