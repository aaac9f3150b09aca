"""Figures of a gait: a Fig. 4.2-style stick-figure strip over two steps, the joint
angles over the step (transcription and re-simulation) and the joint torques."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from problems.common.figures import figure, save_figure
from problems.gaits.judge import Gait
from problems.gaits.stick_figure import draw_ground, draw_walker


def draw_gait_strip(ax, gait: Gait, model, steps: int = 2, frames_per_step: int = 6) -> None:
    """Stick figures at evenly spaced times over ``steps`` periodic steps."""
    times, states = gait.times, gait.states
    slope = model.params.slope
    picks = np.linspace(0, len(times) - 1, frames_per_step + 1).round().astype(int)[:-1]
    total = steps * frames_per_step
    for step in range(steps):
        for k, i in enumerate(picks):
            alpha = 0.3 + 0.7 * (step * frames_per_step + k) / max(1, total - 1)
            draw_walker(ax, model, states[i], origin=step * gait.step_length, slope=slope, alpha=alpha)
    draw_ground(ax, (-0.8, steps * gait.step_length + 0.8), slope)
    ax.set_aspect("equal")
    ax.axis("off")


def plot_gait(path: str | Path, gait: Gait, model) -> None:
    """Write the gait figure to ``path`` (.png at 300 dpi and .pdf, atomically)."""
    fig = figure(figsize=(11, 7.5))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.1, 1.0])
    strip = fig.add_subplot(grid[0, :])
    draw_gait_strip(strip, gait, model)
    speed, length = gait.speed * 3.6, gait.step_length
    strip.set_title(
        f"{gait.request.model} walker, slope {gait.request.slope_deg:g} deg: {speed:.2f} km/h, "
        f"step {length:.3f} m, period {gait.period:.3f} s - {gait.status}"
    )
    angles = fig.add_subplot(grid[1, 0])
    n_q = model.n_q
    for j in range(n_q):
        (line,) = angles.plot(gait.times, np.degrees(gait.states[:, j]), label=model.coordinate_names[j])
        if gait.resim is not None:
            tr = gait.resim.trajectory
            keep = tr.times < gait.resim.period
            t = np.append(tr.times[keep], gait.resim.period)
            x = np.append(tr.states[keep, j], gait.resim.x_minus[j])
            angles.plot(t, np.degrees(x), "--", color=line.get_color(), lw=0.8)
    angles.set_xlabel("time (s)")
    angles.set_ylabel("angle from slope normal (deg)")
    angles.set_title("angles (solid: transcription, dashed: re-simulation)")
    angles.legend(fontsize=7, ncol=2)
    torques = fig.add_subplot(grid[1, 1])
    for j, name in enumerate(model.torque_names):
        torques.plot(gait.times, gait.torques[:, j], label=name)
    torques.set_xlabel("time (s)")
    torques.set_ylabel("torque (N m per kg body mass)")
    torques.set_title("joint torques")
    torques.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
