"""Stick figures of planar walkers (Fig. 4.2 style), drawn in the world frame.

Any planar walker: a model gives ``points`` (slope-frame drawing points), ``point_names``,
``drawing_lines`` (polylines through named points) and ``foot_radius``; feet are drawn as
circles around the points named ``stance_foot`` and ``swing_foot``. The slope frame is
rotated by the slope angle (positive uphill) into the world frame.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle


def slope_to_world(points: np.ndarray, slope: float) -> np.ndarray:
    """Rotate (2, K) slope-frame points by ``slope`` rad into the world frame."""
    c, s = np.cos(slope), np.sin(slope)
    return np.array([[c, -s], [s, c]]) @ points


def draw_walker(ax: Axes, model, x: np.ndarray, origin: float = 0.0, slope: float = 0.0,
                color: str = "k", alpha: float = 1.0, linewidth: float = 2.0) -> None:
    """Draw the walker in state ``x`` with its stance origin at slope-frame x = ``origin`` (m)."""
    pts = np.asarray(model.points(x)) + np.array([[origin], [0.0]])
    world = slope_to_world(pts, slope)
    index = {name: i for i, name in enumerate(model.point_names)}
    for line in model.drawing_lines:
        cols = [index[name] for name in line]
        ax.plot(world[0, cols], world[1, cols], "-", color=color, alpha=alpha, lw=linewidth,
                solid_capstyle="round")
    ax.plot(*world[:, index["hip"]], "o", color=color, alpha=alpha, ms=6)
    if model.foot_radius > 0:
        for foot in ("stance_foot", "swing_foot"):
            ax.add_patch(Circle(tuple(world[:, index[foot]]), model.foot_radius, fill=False,
                                color=color, alpha=alpha, lw=linewidth * 0.5))


def draw_ground(ax: Axes, x_range: tuple[float, float], slope: float = 0.0) -> None:
    """The slope line through the slope-frame origin, from x_range[0] to x_range[1] (m)."""
    ends = slope_to_world(np.array([[x_range[0], x_range[1]], [0.0, 0.0]]), slope)
    ax.plot(ends[0], ends[1], "-", color="0.4", lw=1.0)
