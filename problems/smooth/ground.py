"""The smoother's starting ground plane: a robust plane through the soles of the kinematic
fit's planted feet (issue 12: a start plane 16 cm under the floor and 35 deg off, as the
E_root fit of the spring law gave on the corrupted OpenSim walk, must not happen).

Which points. At every frame the lower foot (along the file's ``up``) whose sole moves
slower than ``PLANTED_SPEED`` horizontally is taken as planted, and its two lowest sole
points as touching (a heel strike touches with the heel, a push-off with the toes, a flat
foot with all four). The plane ``n . p = offset`` through them is fitted by iteratively
reweighted least squares with Tukey's biweight (scale ``ROBUST_SCALE``), so that a swing
foot taken for a planted one, or an outlier frame, does not tilt it. Units: m, m/s.
"""

from __future__ import annotations

import numpy as np

from dynamics.body3d import Body3D
from problems.contact.data import horizontal_axes

FEET = ("l_foot", "r_foot")
PLANTED_SPEED = 1.0
"""m/s: horizontal speed of a foot's sole centre below which the lower foot counts as planted."""
ROBUST_SCALE = 0.03
"""m: Tukey's biweight cut-off; a sole point farther than this from the plane has no weight."""
MIN_POINTS = 6
TILT_PRIOR = 0.05
"""rad: prior std of the ground's slope against the file's ``up`` (about 3 deg)."""
HEIGHT_NOISE = 0.01
"""m: the std of a planted sole point's height about the plane that the prior is weighed against."""


def sole_points(body: Body3D, q: np.ndarray) -> np.ndarray:
    """(T, 2, 4, 3): the sole points of the left and right foot at the poses q (T, n_q)."""
    T = len(q)
    C = np.asarray(body.contact_points.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    segs = np.array(body.contact_point_segments)
    return np.stack([C[:, np.flatnonzero(segs == f)] for f in FEET], axis=1)


def planted_points(soles: np.ndarray, up: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3), stance (N,)): the two lowest sole points of the planted foot of every
    frame that has one, and the index of the stance each belongs to (a foot's planted
    frames less than 3 frames apart; the feet of a two-footed stance alternate as the
    lower one)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    centre = soles.mean(axis=2)                                            # (T, 2, 3)
    step = np.diff(centre, axis=0)
    step = np.concatenate([step[:1], step], axis=0) if len(step) else np.zeros_like(centre)
    horizontal = step - (step @ up)[..., None] * up
    speed = np.linalg.norm(horizontal, axis=2) * fps                        # (T, 2)
    height = soles @ up                                                     # (T, 2, 4)
    lower = np.argmin(height.min(axis=2), axis=1)                          # (T,)
    points, stance = [], []
    last, current, index = [-2, -2], [0, 0], -1        # per foot: last planted frame, its stance
    for t, foot in enumerate(lower):
        if speed[t, foot] < PLANTED_SPEED:
            if last[foot] < t - 2:                      # a gap of 2+ frames starts a new stance
                index += 1
                current[foot] = index
            last[foot] = t
            order = np.argsort(height[t, foot])[:2]
            points.extend(soles[t, foot, order])
            stance.extend([current[foot], current[foot]])
    return np.asarray(points, float).reshape(-1, 3), np.asarray(stance, int)


def robust_plane(points: np.ndarray, up: np.ndarray, stance: np.ndarray | None = None,
                 iterations: int = 20) -> tuple[np.ndarray, float]:
    """(normal (unit, on the side of ``up``), offset (m)) of the plane n . p = offset fitted to
    ``points`` (N, 3): heights h = c + a x + b y over the horizontal axes of ``up``, by IRLS
    with Tukey's biweight (module docstring) and a Gaussian prior of std ``TILT_PRIOR``
    (rad) on the slopes a, b, which keeps the directions the points do not determine (feet
    along one line, feet side by side) level. The frames of one stance are not independent
    measurements of the floor: with ``stance`` (N,) each stance weighs as two points."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    e1, e2 = horizontal_axes(up)
    X = np.column_stack([np.ones(len(points)), points @ e1, points @ e2])
    h = points @ up
    prior = np.diag([0.0, 1.0, 1.0]) * (HEIGHT_NOISE / TILT_PRIOR) ** 2
    stance = np.arange(len(points)) // 2 if stance is None else np.asarray(stance)
    share = 2.0 / np.bincount(stance)[stance]
    weights = np.ones(len(points))
    coef = np.array([np.median(h), 0.0, 0.0])
    for _ in range(iterations):
        w = weights * share
        A = X.T @ (w[:, None] * X) + prior + np.diag([1e-12, 0.0, 0.0])
        coef = np.linalg.solve(A, X.T @ (w * h))
        r = h - X @ coef
        weights = np.where(np.abs(r) < ROBUST_SCALE, (1 - (r / ROBUST_SCALE) ** 2) ** 2, 0.0)
    c, a, b = coef
    normal = up - a * e1 - b * e2
    scale = np.linalg.norm(normal)
    return normal / scale, float(c / scale)


def sole_plane(body: Body3D, q: np.ndarray, up: np.ndarray, fps: float) -> tuple[np.ndarray, float]:
    """The starting plane of the poses ``q`` (T, n_q) at ``fps`` (Hz): :func:`robust_plane`
    through :func:`planted_points`; with fewer than ``MIN_POINTS`` planted points (a clip in
    the air, a hopping foot that never stops), the level plane (normal ``up``) through
    the lowest sole point."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    soles = sole_points(body, q)
    points, stance = planted_points(soles, up, fps)
    if len(points) < MIN_POINTS:
        return up, float((soles @ up).min())
    return robust_plane(points, up, stance)
