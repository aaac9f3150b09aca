"""Particle states of the priors (``interfaces.ParticleState``): arrays with leading dim N.

``DOF_NAMES`` is the column order of every prior's 3D DOFs ``psi`` (rad; see
``dofs3d`` for the Table 3.1 rows and ``body_pose`` for the angle conventions);
``torso_up`` is the heading of the walker's sagittal plane in the world.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

DOF_NAMES = ("torso_side", "torso_front", "torso_up", "l_hip_front", "r_hip_front", "l_hip_up", "r_hip_up",
             "l_knee", "r_knee", "l_ankle_side", "r_ankle_side", "l_ankle_front", "r_ankle_front")
DOF = MappingProxyType({name: i for i, name in enumerate(DOF_NAMES)})


def _take_all(obj, indices: np.ndarray):
    indices = np.asarray(indices, dtype=int)
    changes = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if isinstance(value, dict):
            changes[f.name] = {k: v[indices] for k, v in value.items()}
        else:
            changes[f.name] = value[indices]
    return dataclasses.replace(obj, **changes)


@dataclass(frozen=True)
class WalkerState:
    """N particles of a walker prior.

    ``x`` (N, nx) walker state (slope frame, see ``dynamics.walkers``); ``active`` (N, nl)
    knee-limit flags; ``stance_left`` (N,) whether the walker's stance leg is the left
    leg; ``origin`` (N, 3) world position (m) of the walker's slope-frame origin (the
    stance contact is at origin + contact_x f, f the forward axis of the heading);
    ``heading`` (N,) direction of the walker's plane (rad, ccw about z from world x): the
    torso's yaw (DOF torso_up) at the last heel strike, fixed while the stance foot is
    planted; ``strike_angle`` (N,) stance-foot angle just after the last heel strike (rad; the
    contact rolls along the sole from the heel by R (strike_angle - angle));
    ``psi``/``psi_prev`` (N, 13) the 3D DOFs at t-1 and t-2 (``DOF_NAMES``); ``stride_time``
    (N,) s since the last heel strike; ``fallen`` (N,) particles whose walker fell (hip
    below half the leg length, or a non-finite state): frozen at their last upright state,
    never stepped again; ``extra`` the prior's own statistics (each (N, ...)); ``drift``
    (N, 2) the horizontal displacement (m) of ``origin`` drawn on the last frame by the
    prior's origin diffusion (``WalkerPrior.origin_sd``; zeros without it); ``angle_drift``
    (N, n_q) the displacement (rad) of the walker's angles ``x[:, :n_q]`` drawn on the last
    frame by the prior's angle diffusion (``WalkerPrior.angle_sd``; zeros without it);
    ``placement`` (N, 2) the horizontal displacement (m) of the current stance's origin from
    where the walker's step put it: the drift drawn at the stance's heel strike, as moved since
    (``moves.PlacementMoves``; zeros without origin diffusion). Between heel strikes the
    prior never moves the origin: the stance foot is fixed in the world.
    """

    x: np.ndarray
    active: np.ndarray
    stance_left: np.ndarray
    origin: np.ndarray
    heading: np.ndarray
    strike_angle: np.ndarray
    psi: np.ndarray
    psi_prev: np.ndarray
    stride_time: np.ndarray
    fallen: np.ndarray
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    drift: np.ndarray | None = None
    angle_drift: np.ndarray | None = None
    placement: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.drift is None:
            object.__setattr__(self, "drift", np.zeros((self.x.shape[0], 2)))
        if self.placement is None:
            object.__setattr__(self, "placement", np.zeros((self.x.shape[0], 2)))
        if self.angle_drift is None:
            object.__setattr__(self, "angle_drift", np.zeros((self.x.shape[0], self.x.shape[1] // 2)))

    @property
    def n(self) -> int:
        return int(self.x.shape[0])

    def take(self, indices: np.ndarray) -> "WalkerState":
        """The particles at ``indices`` (copies)."""
        return _take_all(self, indices)


@dataclass(frozen=True)
class KinematicState:
    """N particles of the kinematic prior: ``pelvis``/``pelvis_prev`` (N, 3) world pelvis
    positions (m) at t-1 and t-2, ``legs``/``legs_prev`` (N, 2) thigh sagittal angles
    [left, right] (rad), ``psi``/``psi_prev`` (N, 13) the 3D DOFs (``DOF_NAMES``)."""

    pelvis: np.ndarray
    pelvis_prev: np.ndarray
    legs: np.ndarray
    legs_prev: np.ndarray
    psi: np.ndarray
    psi_prev: np.ndarray

    @property
    def n(self) -> int:
        return int(self.pelvis.shape[0])

    def take(self, indices: np.ndarray) -> "KinematicState":
        """The particles at ``indices`` (copies)."""
        return _take_all(self, indices)
