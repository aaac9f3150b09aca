"""Figures of a contact estimation (``problems.contact --plots DIR``), each written
atomically as PNG (300 dpi) and PDF (:func:`problems.common.figures.save_figure`).

* ``grf.png``: force normal to the estimated ground per foot over time (the reported forces,
  and thin dotted the contact law's own), with the measured force-plate curve where the
  motion file has ``/reference/grf``, and the total against the truth for the built clips
  (``problems.contact.built_clips``);
* ``torques.png``: ankle and knee flexion, hip and shoulder torques about the lateral axis;
* ``root_force.png``: |root force| with and without the contact model;
* ``strip.png``: side-view stick figures with the ground reaction arrows and the estimated
  ground line (thesis Fig. 5.1).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dynamics.gravity import STANDARD_GRAVITY
from problems.common.figures import save_figure, subplots

SIDES = {"left": "tab:blue", "right": "tab:red"}
BONES = (("pelvis", "lumbar"), ("lumbar", "neck"), ("neck", "head"),
         *((f"{s}_{a}", f"{s}_{b}") for s in "lr" for a, b in (
             ("shoulder", "elbow"), ("elbow", "wrist"), ("hip", "knee"), ("knee", "ankle"),
             ("ankle", "heel"), ("heel", "toe"), ("ankle", "mtp"))),
         ("l_shoulder", "r_shoulder"), ("l_hip", "r_hip"), ("neck", "l_shoulder"), ("neck", "r_shoulder"))
TORQUES = (("ankle flexion", "{s}_ankle_flex"), ("knee flexion", "{s}_knee"),
           ("hip, lateral axis", "{s}_hip_y"), ("shoulder, lateral axis", "{s}_shoulder_y"))


def write_plots(directory: Path, result) -> list[Path]:
    """Write the four figures of ``result`` (a :class:`problems.contact.estimation.ContactResult`)
    into ``directory``; returns the PNG paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / name for name in ("grf.png", "torques.png", "root_force.png", "strip.png")]
    for path, draw in zip(paths, (_grf, _torques, _root_force, _strip)):
        save_figure(draw(result), path)
    return paths


def _grf(result):
    f, env, motion = result.forces, result.estimate.environment, result.motion
    t = result.kinematics.t
    fig, ax = subplots(figsize=(9, 4))
    for side, colour in SIDES.items():
        ax.plot(t, f.foot_force[side] @ env.normal, color=colour, label=f"{side} (estimated)")
        ax.plot(t, f.law_foot_force[side] @ env.normal, ":", color=colour, lw=0.9, label=f"{side} (contact law)")
        if motion.reference_grf is not None and side in motion.reference_grf:
            ax.plot(motion.t, motion.reference_grf[side]["force"] @ env.normal, "--", color=colour,
                    label=f"{side} (force plate)")
    if "total_force_n" in motion.reference_attrs and motion.reference_grf is None:  # a built clip without plates: its exact total
        ax.plot(t, f.contact.sum(axis=1) @ env.normal, color="k", lw=1.0, label="total (estimated)")
        ax.plot(motion.t, np.asarray(motion.reference_attrs["total_force_n"]) @ env.normal, "--", color="k",
                label="total (truth)")
    ax.axhline(result.fit.body.total_mass * STANDARD_GRAVITY, color="0.6", lw=0.8, label="body weight")
    ax.set(xlabel="time (s)", ylabel="force normal to the ground (N)",
           title=f"Ground reaction per foot; kN {env.kN:.2f}, dN {env.dN:.2f}, dT {env.dT:.2f}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _torques(result):
    names = list(result.fit.body.joint_torque_names)
    tau, t = result.forces.joint_torques, result.kinematics.t
    fig, axes = subplots(len(TORQUES), 1, figsize=(9, 9), sharex=True)
    for ax, (label, pattern) in zip(axes, TORQUES):
        for side, colour in SIDES.items():
            ax.plot(t, tau[:, names.index(pattern.format(s=side[0]))], color=colour, label=side)
        ax.set_ylabel(f"{label}\n(N m)", fontsize=8)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Joint torques (ball joints: component in the parent frame, acting on the child)")
    fig.tight_layout()
    return fig


def _root_force(result):
    f, t = result.forces, result.kinematics.t
    fig, ax = subplots(figsize=(9, 4))
    ax.plot(t, np.linalg.norm(f.root_force_no_contact, axis=1), color="0.5", label="without contact model")
    ax.plot(t, np.linalg.norm(f.root_force, axis=1), color="k", label="with the estimated contact")
    ax.set(xlabel="time (s)", ylabel="|root force| (N)",
           title=f"Root force: the contact model explains {100 * result.explained_fraction:.1f} %")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _strip(result, count: int = 8, spacing: float = 0.9):
    """Side view of ``count`` evenly spaced frames, each figure moved along x so that its
    pelvis sits ``spacing`` metres after the previous one (a strip, as thesis Fig. 5.1),
    with its ground reaction arrows and the estimated ground under it."""
    body, kin, f = result.fit.body, result.kinematics, result.forces
    env = result.estimate.environment
    names = list(body.landmark_names)
    frames = np.linspace(0, len(kin.t) - 1, count).round().astype(int)
    P = np.asarray(body.landmarks.map(len(frames))(kin.q[frames].T)).reshape(3, -1, len(frames), order="F")
    weight = body.total_mass * STANDARD_GRAVITY
    scale = 0.5 / weight  # 0.5 m per body weight
    fig, ax = subplots(figsize=(12, 4))
    for k, frame in enumerate(frames):
        pts = P[:, :, k]
        pelvis = pts[:, names.index("pelvis")]
        shift = k * spacing - pelvis[0]
        for a, b in BONES:
            i, j = names.index(a), names.index(b)
            colour = SIDES["left"] if a.startswith("l_") else SIDES["right"] if a.startswith("r_") else "k"
            ax.plot(pts[0, [i, j]] + shift, pts[2, [i, j]], color=colour, lw=1.2)
        for side, colour in SIDES.items():
            cop, force = f.foot_cop[side][frame], f.foot_force[side][frame]
            if np.all(np.isfinite(cop)):
                ax.annotate("", xy=(cop[0] + shift + scale * force[0], cop[2] + scale * force[2]),
                            xytext=(cop[0] + shift, cop[2]), arrowprops=dict(arrowstyle="->", color=colour, lw=1.5))
        x = pelvis[0] + np.array([-0.4, 0.4])
        ground = (env.offset - env.normal[0] * x - env.normal[1] * pelvis[1]) / env.normal[2]
        ax.plot(x + shift, ground, color="tab:green", lw=2, label="estimated ground" if k == 0 else None)
        ax.text(k * spacing, float(np.nanmax(P[2])) + 0.05, f"{kin.t[frame]:.2f} s", ha="center", fontsize=7)
    ax.set_aspect("equal")
    ax.set(xlabel="x (m), each figure moved along x", ylabel="z (m)",
           title="Fitted motion and ground reaction forces (arrows: 0.5 m per body weight)")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig
