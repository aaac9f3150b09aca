"""Figures of one smoothing run (issue 12 item 3): what the CLI's ``--plots DIR`` writes.

:func:`write_plots` draws, each as PDF and 300-dpi PNG (:mod:`problems.common.figures`):

* ``joint_tracks``: x, y, z (m, world frame) against time (s) of the pelvis, an ankle, a toe
  and a wrist: the input's observations (dots), the result (line) and, when the input has
  ``/reference/joints/positions``, the clean clip (dashed);
* ``foot_contact`` (thesis Fig. 6.5): tangential speed (m/s, parallel to the estimated
  plane) against height above the estimated plane (m) of the heel, mtp and toe markers, for
  the input (red; central differences of frames observed on both sides), the result (blue)
  and the clean clip (green), and of the result body's 8 sole contact points (navy; the
  points the contact acts on and the foot metrics score: on the OpenSim walk the markers
  are shoe markers 3-8 cm above the floor in stance), from 5 cm below the plane (lower if
  the result's soles go lower) over 20 cm. A pelvis-relative input has no height or speed in the world, so it is
  left out;
* ``ground_projection`` (thesis Fig. 6.6): the ankles and toes projected onto the
  estimated plane (m, in-plane axes e1 = the world x projected onto the plane, e2 = n x e1),
  input against result;
* ``joint_torques``: every joint torque of the result (N m) against time;
* ``grf``: per foot, the normal (along the estimated normal) and tangential magnitude of
  the estimated ground reaction force (N), with the force plates of ``/reference/grf``
  (normal = component along the file's ``up``) when the input has them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from problems.common.figures import save_figure, subplots
from problems.mocap.motion import Motion
from problems.smooth.metrics import result_soles
from problems.smooth.result import SmoothResult

TRACK_JOINTS = ("pelvis", "l_ankle", "r_toe", "l_wrist")
SOLE_POINTS = ("l_heel", "l_mtp", "l_toe", "r_heel", "r_mtp", "r_toe")
COLORS = {"input": "tab:red", "result": "tab:blue", "result soles": "navy", "clean": "tab:green"}


def _joint(names, positions, name) -> np.ndarray:
    return np.asarray(positions)[:, list(names).index(name)] if name in names else None


def _plane_axes(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-plane unit axes: world x projected onto the plane (y if x is along n), and n x e1."""
    n = np.asarray(n, dtype=float)
    for a in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        e1 = a - np.dot(a, n) * n
        if np.linalg.norm(e1) > 1e-6:
            e1 /= np.linalg.norm(e1)
            return e1, np.cross(n, e1)
    raise ValueError("degenerate plane normal")


def _tracks(result: SmoothResult, motion: Motion, path: Path) -> tuple[Path, Path]:
    joints = [j for j in TRACK_JOINTS if j in result.joint_names]
    fig, axes = subplots(len(joints), 3, figsize=(11, 2.1 * len(joints) + 0.6), sharex=True, squeeze=False,
                         constrained_layout=True)
    for row, name in zip(axes, joints):
        res = _joint(result.joint_names, result.joints, name)
        inp = _joint(motion.names, motion.positions, name)
        ref = _joint(motion.names, motion.reference_positions, name) if motion.reference_positions is not None else None
        for k, ax in enumerate(row):
            if inp is not None:
                ax.plot(motion.t, inp[:, k], ".", ms=3, color=COLORS["input"], label="input")
            if ref is not None:
                ax.plot(motion.t, ref[:, k], "--", lw=1, color=COLORS["clean"], label="clean")
            ax.plot(result.t, res[:, k], "-", lw=1.2, color=COLORS["result"], label="result")
            ax.set_ylabel(f"{name} {'xyz'[k]} (m)")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("joint tracks before (input" + (", pelvis-relative" if motion.root_relative else "")
                 + ") and after smoothing")
    return save_figure(fig, path)


def _height_speed(names, positions, fps, plane) -> tuple[np.ndarray, np.ndarray]:
    """Heights above the plane (m) and tangential speeds (m/s) of the foot markers
    (``names``, or every point when ``names`` is None), by central differences over frames
    observed on both sides."""
    n, d = plane
    idx = [list(names).index(p) for p in SOLE_POINTS if p in names] if names is not None else slice(None)
    p = np.asarray(positions)[:, idx]
    if len(p) < 3:
        return np.empty(0), np.empty(0)
    v = (p[2:] - p[:-2]) * fps / 2.0
    tangential = v - (v @ n)[..., None] * n
    h = p[1:-1] @ n - d
    speed = np.linalg.norm(tangential, axis=-1)
    ok = np.isfinite(h) & np.isfinite(speed)
    return h[ok], speed[ok]


def _foot_contact(result: SmoothResult, motion: Motion, path: Path) -> tuple[Path, Path]:
    plane = (np.asarray(result.ground_normal), float(result.ground_offset))
    fig, ax = subplots(figsize=(6.5, 4.5), constrained_layout=True)
    series = [("result", result.joint_names, result.joints, result.fps)]
    soles = result_soles(result, motion)
    if soles is not None:
        series.append(("result soles", None, soles, result.fps))
    if not motion.root_relative:
        series.insert(0, ("input", motion.names, motion.positions, motion.fps))
        if motion.reference_positions is not None:
            series.append(("clean", motion.names, motion.reference_positions, motion.fps))
    lowest = []
    for label, names, positions, fps in series:
        h, s = _height_speed(names, positions, fps, plane)
        ax.scatter(h, s, s=4, alpha=0.5, color=COLORS[label], label=label)
        if label.startswith("result") and h.size:
            lowest.append(float(np.percentile(h, 1)))
    ax.axvline(0.0, color="k", lw=0.8)
    lo = min([-0.05] + [v - 0.02 for v in lowest])           # the bottom 20 cm of the result's soles
    ax.set_xlim(lo, max(0.15, lo + 0.2))
    ax.set_ylim(0.0, None)
    ax.set_xlabel("height above the estimated plane (m)")
    ax.set_ylabel("tangential speed (m/s)")
    ax.set_title("foot contact: heel, mtp, toe markers and the body's sole points (cf. thesis Fig. 6.5)",
                 fontsize=9)
    ax.legend(fontsize=8, markerscale=3)
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def _ground_projection(result: SmoothResult, motion: Motion, path: Path) -> tuple[Path, Path]:
    n = np.asarray(result.ground_normal)
    e1, e2 = _plane_axes(n)
    panels = [("result", result.joint_names, result.joints)]
    if not motion.root_relative:
        panels.insert(0, ("input", motion.names, motion.positions))
    fig, axes = subplots(len(panels), 1, figsize=(10, 3.2 * len(panels) + 0.6), squeeze=False, sharex=False,
                         sharey=False, constrained_layout=True)
    for ax, (label, names, positions) in zip(axes[:, 0], panels):
        for name, style in (("l_ankle", "-"), ("r_ankle", "-"), ("l_toe", ":"), ("r_toe", ":")):
            p = _joint(names, positions, name)
            if p is None:
                continue
            ax.plot(p @ e1, p @ e2, style, lw=1, color="tab:blue" if name[0] == "l" else "tab:orange",
                    label=f"{name} ({label})")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("e1 on the estimated plane (m)")
        ax.set_ylabel("e2 on the estimated plane (m)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=4)
    fig.suptitle("ground projection of ankles (solid) and toes (dotted) (cf. thesis Fig. 6.6)")
    return save_figure(fig, path)


def _torques(result: SmoothResult, path: Path) -> tuple[Path, Path]:
    names = list(result.torque_names)
    cols = 4
    rows = -(-len(names) // cols)
    # fixed margins: the constrained layout of 24 panels took half of this figure's time
    fig, axes = subplots(rows, cols, figsize=(12, 1.7 * rows + 0.5), sharex=True, squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.06, top=0.93, wspace=0.35, hspace=0.45)
    tau = np.asarray(result.joint_torques)
    for i, ax in enumerate(axes.flat):
        if i >= len(names):
            ax.set_visible(False)
            continue
        ax.plot(result.t, tau[:, i], lw=1, color=COLORS["result"])
        ax.set_title(names[i], fontsize=8)
        ax.set_ylabel("N m", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("joint torques of the smoothed motion")
    return save_figure(fig, path)


def _grf(result: SmoothResult, motion: Motion, path: Path) -> tuple[Path, Path]:
    n = np.asarray(result.ground_normal)
    fig, axes = subplots(2, 2, figsize=(11, 6), sharex=True, squeeze=False, constrained_layout=True)
    for row, side in zip(axes, ("left", "right")):
        f = np.asarray(result.grf[side])
        normal = f @ n
        tangential = np.linalg.norm(f - normal[:, None] * n, axis=1)
        row[0].plot(result.t, normal, color=COLORS["result"], label="estimated")
        row[1].plot(result.t, tangential, color=COLORS["result"], label="estimated")
        if motion.reference_grf is not None and side in motion.reference_grf:
            plate = np.asarray(motion.reference_grf[side]["force"])
            pn = plate @ motion.up
            pt = np.linalg.norm(plate - pn[:, None] * motion.up, axis=1)
            row[0].plot(motion.t, pn, "--", color="k", label="force plate")
            row[1].plot(motion.t, pt, "--", color="k", label="force plate")
        row[0].set_ylabel(f"{side} normal force (N)")
        row[1].set_ylabel(f"{side} tangential force (N)")
        for ax in row:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(f"ground reaction forces (body weight {result.mass_kg * 9.81:.0f} N)")
    return save_figure(fig, path)


def write_plots(result: SmoothResult, motion: Motion, directory: Path) -> list[Path]:
    """Write the module's five figures for ``result`` of the input ``motion`` into
    ``directory`` (created if absent); returns the PDF and PNG paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    paths += _tracks(result, motion, directory / "joint_tracks")
    paths += _foot_contact(result, motion, directory / "foot_contact")
    paths += _ground_projection(result, motion, directory / "ground_projection")
    paths += _torques(result, directory / "joint_torques")
    paths += _grf(result, motion, directory / "grf")
    return paths
