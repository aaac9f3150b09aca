"""Figures of a gait: a Fig. 4.2-style stick-figure strip over a few steps (figures spaced
so that they do not overlap, with a 0.5 m scale bar), the joint angles over the step
(transcription solid, re-simulation dashed) and the joint torques; legends outside the
axes, coordinates named in words. A failed gait is drawn too: times and states are read
off the solution itself, whatever mesh it ended on."""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType

import numpy as np

from problems.common.figures import figure, save_figure
from problems.gaits.gait_file import solution_array, solution_times
from problems.gaits.judge import Gait
from problems.gaits.stick_figure import draw_ground, draw_walker

COORDINATE_WORDS = MappingProxyType({
    "phiTo": "torso", "phiT1": "stance thigh", "phiS1": "stance shank", "phiT2": "swing thigh",
    "phiS2": "swing shank", "phi1": "stance leg", "phi2": "swing leg",
})
"""Model coordinate -> what it is (an absolute angle from the slope normal, ccw positive)."""
TORQUE_WORDS = MappingProxyType({"stance_knee": "stance knee", "swing_knee": "swing knee", "hip": "hip",
                                 "torso": "torso (at the stance hip)"})
SCALE_BAR_M = 0.5


def draw_gait_strip(ax, gait: Gait, model, steps: int = 2, frames_per_step: int = 4, spacing: float | None = None,
                    scale_bar: bool = True) -> None:
    """Stick figures at evenly spaced times over ``steps`` periodic steps, their hips
    ``spacing`` m apart along the slope (default 1.2 x the larger of leg and step length)
    so that none overlap; the slope line under all, lighter figures are earlier."""
    states = solution_array(gait, "X")
    slope = model.params.slope
    leg = float(getattr(model.params, "leg_length", 1.0))
    gap = spacing if spacing is not None else 1.2 * max(leg, gait.step_length)
    hip = list(model.point_names).index("hip")
    times = solution_times(gait)
    fractions = np.arange(frames_per_step) / frames_per_step
    picks = [int(np.argmin(np.abs(times - f * times[-1]))) for f in fractions]  # evenly spaced in time
    total = steps * frames_per_step
    for step in range(steps):
        for k, i in enumerate(picks):
            n = step * frames_per_step + k
            alpha = 0.35 + 0.65 * n / max(1, total - 1)
            hip_x = float(np.asarray(model.points(states[i]))[0, hip])
            draw_walker(ax, model, states[i], origin=n * gap - hip_x, slope=slope, alpha=alpha)
    draw_ground(ax, (-0.8 * gap, (total - 0.2) * gap), slope)
    ax.set_aspect("equal")
    ax.axis("off")
    if scale_bar:
        x0, y0 = -0.7 * gap, -0.2
        ax.plot([x0, x0 + SCALE_BAR_M], [y0, y0], "-", color="k", lw=2.5)
        ax.text(x0 + SCALE_BAR_M / 2, y0 - 0.05, f"{SCALE_BAR_M:g} m", ha="center", va="top", fontsize=9)


def plot_gait(path: str | Path, gait: Gait, model) -> None:
    """Write the gait figure to ``path`` (.png at 300 dpi and .pdf, atomically)."""
    fig = figure(figsize=(13, 9))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.0, 1.0], hspace=0.3, wspace=0.25, bottom=0.14, top=0.93)
    strip = fig.add_subplot(grid[0, :])
    draw_gait_strip(strip, gait, model)
    speed, length = gait.speed * 3.6, gait.step_length
    verdict = gait.status + (f" ({gait.reason})" if gait.reason else "")
    if len(verdict) > 110:
        verdict = verdict[:107] + "..."
    strip.set_title(
        f"{gait.request.model} walker, slope {gait.request.slope_deg:g} deg: {speed:.2f} km/h, "
        f"step {length:.3f} m, period {gait.period:.3f} s - {verdict}\n"
        f"poses at 0, 1/4, 1/2, 3/4 of each step, spread out along the slope (lighter = earlier)", fontsize=10)
    times, states = solution_times(gait), solution_array(gait, "X")
    angles = fig.add_subplot(grid[1, 0])
    for j, name in enumerate(model.coordinate_names):
        (line,) = angles.plot(times, np.degrees(states[:, j]), label=COORDINATE_WORDS.get(name, name))
        if gait.resim is not None:
            tr = gait.resim.trajectory
            keep = tr.times < gait.resim.period
            t = np.append(tr.times[keep], gait.resim.period)
            x = np.append(tr.states[keep, j], gait.resim.x_minus[j])
            angles.plot(t, np.degrees(x), "--", color=line.get_color(), lw=0.9)
    angles.set_xlabel("time since heel strike (s)")
    angles.set_ylabel("angle from the slope normal (deg, ccw)")
    angles.set_title("segment angles (solid: optimised, dashed: re-simulated)", fontsize=10)
    angles.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    torques = fig.add_subplot(grid[1, 1])
    values = solution_array(gait, "torques")
    for j, name in enumerate(model.torque_names):
        torques.plot(times, values[:, j], label=TORQUE_WORDS.get(name, name))
    torques.set_xlabel("time since heel strike (s)")
    torques.set_ylabel("joint torque (N m/kg body mass)")
    torques.set_title("spring torques", fontsize=10)
    torques.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    save_figure(fig, path)
