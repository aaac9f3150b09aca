"""A walker's feet do not go through the ground: a one-sided term on the lowest sole point (a
measured option of the video tracker, off by default; world frame, m, z up, ground z = 0).

Why: on the turning video render the AW tracker's MAP puts a toe 5-11 cm under the ground on 31 of
the first 90 frames (the walk: 5 of 191; ``results/track/kp-turn``). A foot under the ground
projects lower in the image than the same body's foot on it, so a body farther from the camera
than the person still reaches the silhouette's bottom (``sole.py``'s depth cue) and the bottom of
the image extent: the depth cues are spent on the penetration. A walker stands on its stance
contact, but its 3D DOFs (ankle, hip, torso) can still roll a toe through the floor. This term
multiplies the likelihood by exp(-min(0, z) ^ 2 / (2 ``sigma_m`` ^ 2)), z the lowest sole point
(heels, balls, toes): nothing above the ground, a Gaussian fall-off below it (unlike
``ground_contact.GroundContact``, which pulls the kinematic prior's floating body down as well).

Measured at 2 cm with the sole term (``sole_sd_px=2``), AW video cases, 100 particles, abs / rel mm, sole
alone -> with it (results/track/kp-turn job 2): turning walk seed 0 2025.1 / 263.1 (kept) -> 1271.1 / 202.7
(lost at 154), seed 1 1597.9 / 251.9 (lost at 145) -> 2146.6 / 296.2 (kept), walk seed 0 95.6 / 59.9 ->
224.8 / 71.5: the penetration halves, the depth still drifts; not used. With the truth's heading given (a
diagnostic, results/track/kp-turn job 4) it does pin the depth: turning seed 0 551.1 / 121.9 -> 271.6 / 65.8,
seed 1 611.6 / 75.3 -> 294.9 / 64.6 (the relative error within the video target on both): the lever for when the
tracker finds the heading.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from problems.track.interfaces import Likelihood

SOLE_SUFFIXES = ("heel", "mtp", "toe")
ABOVE_GROUND_SIGMA_M = 0.02
"""sd (m) of the fall-off below the ground: the truth's lowest sole joint on the renders sits at
+0.1..+1.3 cm, so 2 cm under it costs half a log unit."""


@dataclass(frozen=True)
class AboveGround:
    """``likelihood`` times the one-sided ground term (module doc); for likelihoods without
    Gauss-Newton residuals (video): it hides any ``residuals`` of the inner likelihood."""

    likelihood: Likelihood
    sigma_m: float = ABOVE_GROUND_SIGMA_M

    def __post_init__(self) -> None:
        if not self.sigma_m > 0:
            raise ValueError(f"sigma_m must be > 0 m, got {self.sigma_m!r}")

    @property
    def n_frames(self) -> int:
        return self.likelihood.n_frames

    def log_likelihood(self, frame: int, joints: np.ndarray, names: Sequence[str],
                       previous: np.ndarray | None = None) -> np.ndarray:
        """(N,) inner log-likelihood - min(0, lowest sole height) ^ 2 / (2 sigma ^ 2)."""
        inner = np.asarray(self.likelihood.log_likelihood(frame, joints, names, previous=previous), dtype=float)
        soles = [j for j, n in enumerate(names) if n[2:] in SOLE_SUFFIXES]
        if not soles:
            return inner
        below = np.minimum(np.min(np.asarray(joints)[:, soles, 2], axis=1), 0.0)
        return inner - 0.5 * (below / self.sigma_m) ** 2
