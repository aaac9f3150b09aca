"""The contracts between the parts of the tracker: particle states, motion priors,
likelihoods. Each part (SMC engine, walker and kinematic priors, keypoint and image
likelihoods) is written against these protocols only.

Conventions: N particles; world frame of the motion file (right-handed, metres, z up
unless the camera/motion says otherwise); joints are named from the FORMATS.md vocabulary.
Everything is vectorised over particles: no Python loop over particles anywhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence, TypeVar

import numpy as np

S = TypeVar("S", bound="ParticleState")


class ParticleState(Protocol):
    """A set of N particle states (arrays with leading dimension N)."""

    @property
    def n(self) -> int:
        """Number of particles."""
        ...

    def take(self: S, indices: np.ndarray) -> S:
        """The particles at ``indices`` (int array, any length): resampling and ancestry."""
        ...


@dataclass(frozen=True)
class ArrayState:
    """The simplest ParticleState: one array ``x`` of shape (N, ...)."""

    x: np.ndarray

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    def take(self, indices: np.ndarray) -> "ArrayState":
        return ArrayState(self.x[indices])


class MotionPrior(Protocol):
    """A stochastic motion model stepped one frame (1/fps s) at a time for all particles."""

    joint_names: tuple[str, ...]
    fps: float

    def step(self, state: S, rng: np.random.Generator) -> S:
        """Sample the state at the next frame for every particle."""
        ...

    def joints(self, state: ParticleState) -> np.ndarray:
        """World joint positions (N, len(joint_names), 3) in m."""
        ...


class Likelihood(Protocol):
    """log p(observation of frame ``frame`` | body pose), for each particle."""

    n_frames: int

    def log_likelihood(self, frame: int, joints: np.ndarray,
                       names: Sequence[str], previous: np.ndarray | None = None) -> np.ndarray:
        """(N,) log-likelihoods of world joints (N, J, 3) (m) at frame ``frame``;
        ``previous`` (N, J, 3): the same particles' joints at ``frame - 1`` (optical flow),
        None at the first frame."""
        ...
