"""The root of the smoother's poses: where a pelvis-relative track's root starts
(:func:`planted_root`) and the physical residual wrench on it (:func:`root_wrench`).

Frames: world frame of the input (metres, seconds); poses are ``Body3D`` coordinates.
"""

from __future__ import annotations

import numpy as np

from dynamics.body3d import Body3D
from ocp.differences import PoseLayout, forward_differences

FEET = ("l_foot", "r_foot")
"""The segments whose contact points are the soles."""


def planted_root(body: Body3D, q: np.ndarray, up: np.ndarray, fps: float) -> np.ndarray:
    """Root positions for pelvis-relative poses: each frame lifted so that its lowest sole
    point is at height 0 along ``up``, and moved horizontally so that the lower foot's
    soles do not slide from one frame to the next."""
    T = len(q)
    q = q.copy()
    q[:, 0:3] = 0.0
    C = np.asarray(body.contact_points.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    segs = np.array(body.contact_point_segments)
    feet = [np.flatnonzero(segs == f) for f in FEET]
    height = C @ up
    sole = np.stack([height[:, idx].min(axis=1) for idx in feet], axis=1)     # (T, 2)
    centre = np.stack([C[:, idx].mean(axis=1) for idx in feet], axis=1)        # (T, 2, 3)
    root = np.zeros((T, 3))
    root[:, :] = -sole.min(axis=1)[:, None] * up
    horizontal = np.zeros(3)
    for t in range(1, T):
        foot = int(np.argmin(sole[t - 1]))
        step = centre[t, foot] - centre[t - 1, foot]
        horizontal = horizontal - (step - (step @ up) * up)
        root[t] += horizontal
    return root


def root_wrench(body: Body3D, q: np.ndarray, rate_hz: float, f_contact: np.ndarray,
                gravity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(root force (3, T-2) N, root torque (3, T-2) N m): the physical residual wrench of
    the poses ``q`` (T, n_q) at ``rate_hz`` with the contact forces ``f_contact``
    (3 x Nc(T-2), N, as ``EnergyFunctions.dynamics`` maps them) and ``gravity`` (m/s^2);
    the energy's own ``root_force`` output is the whitened one with the distributed
    contact model (:mod:`problems.smooth.forces`)."""
    T = len(q)
    v, vdot = forward_differences(q, 1.0 / rate_hz, PoseLayout.of(body))
    _, rf, rt = body.inverse_dynamics.map(T - 2)(q[:-2].T, v[:T - 2].T, vdot[:T - 2].T,
                                                 f_contact, np.asarray(gravity, float))
    return np.asarray(rf), np.asarray(rt)
