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
ANKLES = ("l_ankle", "r_ankle")
"""The landmarks of the feet's ankle joints, in the order of :data:`FEET`."""
LEVELS = ("ankle", "sole")
"""How :func:`planted_root` measures a foot's height: its ankle, or its lowest sole point."""


def _frames(f, q: np.ndarray) -> np.ndarray:
    """(T, N, 3): the points of the mapped casadi Function ``f`` at the poses ``q`` (T, n_q)."""
    T = len(q)
    return np.asarray(f.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)


def planted_root(body: Body3D, q: np.ndarray, up: np.ndarray, fps: float, level: str = "ankle") -> np.ndarray:
    """Root positions (T, 3) m for pelvis-relative poses ``q`` (T, n_q): each frame lifted so
    that its lower foot is on height 0 along ``up``, and moved horizontally so that the lower
    foot's soles do not slide from one frame to the next. A foot's height (``level``, one of
    :data:`LEVELS`) is that of its ankle landmark less the body's ankle height over a flat
    sole (``"ankle"``, the default) or that of its lowest sole point (``"sole"``, the rule
    before session 10).

    The ankle by default: a foot the kinematic fit of a noisy track has pitched or rolled dips
    a sole point up to 9 cm below a flat sole (a 15 cm sole pitched 40 deg toe-down), and the
    lowest sole point lifts the whole body by it: on the corpus case
    opensim_gait2354_walk-relative the start's centre-of-mass height is 31.7 mm RMS off the
    clean fit's by the sole, 15.0 mm by the ankle (``python -m problems.smooth.start_check``),
    and the smoother's result kept that start's hump (its right-foot GRF peak 62.8 % over the
    plate's by the sole, 23.5 % by the ankle; whole clip at 60 Hz, results/README.md
    "Smoothing")."""
    if level not in LEVELS:
        raise ValueError(f"level must be one of {LEVELS}, got {level!r}")
    T = len(q)
    q = q.copy()
    q[:, 0:3] = 0.0
    C = _frames(body.contact_points, q)
    segs = np.array(body.contact_point_segments)
    feet = [np.flatnonzero(segs == f) for f in FEET]
    centre = np.stack([C[:, idx].mean(axis=1) for idx in feet], axis=1)        # (T, 2, 3)
    if level == "ankle":
        L = _frames(body.landmarks, q)
        ankle_height = body.skeleton.dimensions.geometry["ankle_height"]
        height = np.stack([L[:, body.landmark_names.index(a)] @ up - ankle_height for a in ANKLES], axis=1)
    else:
        height = np.stack([(C[:, idx] @ up).min(axis=1) for idx in feet], axis=1)   # (T, 2)
    root = np.zeros((T, 3))
    root[:, :] = -height.min(axis=1)[:, None] * up
    horizontal = np.zeros(3)
    for t in range(1, T):
        foot = int(np.argmin(height[t - 1]))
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
