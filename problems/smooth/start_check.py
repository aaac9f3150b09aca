"""``python -m problems.smooth.start_check --case NAME [--seeds 0,1,...]``: what the smoother's
start gets wrong on a corpus case (:mod:`problems.smooth.corpus`, whole clip), against the
clean clip; issue 12 item 5's ground, gravity and GRF targets. No solve.

World-frame case (``-global``): the start plane (:func:`problems.smooth.ground.sole_plane`
through the 3 Hz kinematic fit, also the tilt prior's centre) against ``/reference/ground``:
angle (deg) and its tilt along the two horizontal axes (deg; ``horizontal_axes`` of ``up``),
offset error (mm, as the evaluation: the clean pelvis over both planes), the planted sole
points' heights over the true ground (median and inter-quartile range, mm); then the same
plane with one cause replaced at a time: the ankle pronation set to 0 or to the clean fit's,
the noisy data fitted with the clean clip's lengths (and the lengths that differ by more
than 3 mm), and the clean clip's own fit. ``--seeds``: the start plane of each corpus seed.

Pelvis-relative case (``-relative``): the start's vertical centre-of-mass path (3 Hz fit,
root by :func:`problems.smooth.root.planted_root`, by the ankle and by the lowest sole point)
against the clean clip's 3 Hz fit: height error about its mean (RMS, mm), height range (mm),
m a_com (N, second differences at the clip's rate) RMS, RMS difference and correlation with
the clean fit's; with force plates, the plates' total minus the weight beside it.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from typing import Sequence

import numpy as np

from dynamics.body3d import Body3D
from problems.common.cli import Parser
from problems.contact.data import horizontal_axes
from problems.mocap.motion import Motion
from problems.smooth.ground import planted_points, sole_plane, sole_points
from problems.smooth.metrics import G, angle_deg, ground_offset_error_mm
from problems.smooth.root import LEVELS, planted_root

LENGTH_REPORT_M = 0.003
"""Lengths of the noisy fit that differ from the clean fit's by more than this (m) are listed."""


def plane_line(label: str, body: Body3D, q: np.ndarray, motion: Motion) -> str:
    """The start plane of poses ``q`` (T, n_q) of ``body`` against ``motion``'s true ground."""
    truth = motion.reference_ground
    up = np.asarray(motion.up, float)
    e1, e2 = horizontal_axes(up)
    n, offset = sole_plane(body, q, up, motion.fps)
    points, _ = planted_points(sole_points(body, q), up, motion.fps)
    h = 1000.0 * (points @ np.asarray(truth[0]) - truth[1])
    pelvis = np.asarray(motion.reference_positions)[:, motion.names.index("pelvis")]
    return (f"  {label}: plane {angle_deg(n, truth[0]):.2f} deg (tilt e1 {np.degrees(np.arcsin(n @ e1)):+.2f}, "
            f"e2 {np.degrees(np.arcsin(n @ e2)):+.2f}), offset error "
            f"{ground_offset_error_mm((n, offset), truth, pelvis, pelvis):.1f} mm; planted sole points over the "
            f"true ground median {np.median(h):.1f} mm, IQR {np.subtract(*np.percentile(h, [75, 25])):.1f} mm "
            f"({len(h)} points)")


def com_path(body: Body3D, q: np.ndarray, up: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """(height (T,) m, m a (T-2,) N) of the centre of mass along ``up``; second differences."""
    from problems.contact.ballistic import centre_of_mass
    z = centre_of_mass(body, q) @ up
    return z, body.total_mass * (z[2:] - 2 * z[1:-1] + z[:-2]) * fps ** 2


def com_line(label: str, z: np.ndarray, ma: np.ndarray, z_ref: np.ndarray, ma_ref: np.ndarray) -> str:
    """One line comparing a COM path (heights m, m a N) with the reference path's."""
    d = (z - z_ref) - np.mean(z - z_ref)
    return (f"  {label}: COM height error about its mean RMS {1000 * np.sqrt(np.mean(d ** 2)):.1f} mm, range "
            f"{1000 * np.ptp(z):.1f} mm (clean fit {1000 * np.ptp(z_ref):.1f}); m a_com RMS "
            f"{np.sqrt(np.mean(ma ** 2)):.0f} N (clean fit {np.sqrt(np.mean(ma_ref ** 2)):.0f}), RMS difference "
            f"{np.sqrt(np.mean((ma - ma_ref) ** 2)):.0f} N, r {np.corrcoef(ma, ma_ref)[0, 1]:.2f}")


def _fits(motion: Motion):
    from problems.mocap.kinematic_fit import fit_motion
    from problems.smooth.smoother import INIT_SMOOTHNESS_S
    clean = replace(motion, positions=np.array(motion.reference_positions), root_relative=False)
    return (fit_motion(motion, smoothness=INIT_SMOOTHNESS_S), fit_motion(clean, smoothness=INIT_SMOOTHNESS_S),
            lambda lengths: fit_motion(motion, lengths=lengths, smoothness=INIT_SMOOTHNESS_S))


def world_lines(motion: Motion) -> list[str]:
    """The world-frame case's lines (module docstring)."""
    noisy, clean, refit = _fits(motion)
    body, q = noisy.body, noisy.q
    pron = [body.q_names.index(f"{s}_ankle_pron") for s in ("l", "r")]
    lines = []
    for label, fit in (("noisy fit", noisy), ("clean fit", clean)):
        p = np.degrees(np.abs(fit.q[:, pron]))
        lines.append(f"  {label}: ankle pronation median |.| L {np.median(p[:, 0]):.1f} R {np.median(p[:, 1]):.1f} "
                     f"deg, max {p.max():.0f}")
    lines.append(plane_line("start (noisy fit)", body, q, motion))
    zero, cleaned = q.copy(), q.copy()
    zero[:, pron] = 0.0
    cleaned[:, pron] = clean.q[:, pron]
    lines.append(plane_line("noisy fit, pronation 0", body, zero, motion))
    lines.append(plane_line("noisy fit, the clean fit's pronation", body, cleaned, motion))
    diff = {k: round(1000 * (noisy.lengths[k] - v), 1) for k, v in clean.lengths.items()
            if k in noisy.lengths and abs(noisy.lengths[k] - v) > LENGTH_REPORT_M}
    lines.append(f"  noisy - clean lengths (mm, beyond {1000 * LENGTH_REPORT_M:g}): {diff}")
    same = refit(clean.lengths)
    lines.append(plane_line("noisy data fitted with the clean lengths", same.body, same.q, motion))
    lines.append(plane_line("clean fit", clean.body, clean.q, motion))
    return lines


def relative_lines(motion: Motion) -> list[str]:
    """The pelvis-relative case's lines (module docstring)."""
    noisy, clean, _ = _fits(motion)
    up = np.asarray(motion.reference_ground[0], float)
    z_ref, ma_ref = com_path(clean.body, clean.q, up, motion.fps)
    lines = []
    if motion.reference_grf is not None:
        plates = sum(np.nan_to_num(np.asarray(g["force"])) @ up for g in motion.reference_grf.values())
        need = (plates - clean.body.total_mass * G)[:-2]
        lines.append(f"  plates: total - weight RMS {np.sqrt(np.mean(need ** 2)):.0f} N; the clean fit's m a_com "
                     f"against it: r {np.corrcoef(ma_ref, need)[0, 1]:.2f}, RMS difference "
                     f"{np.sqrt(np.mean((ma_ref - need) ** 2)):.0f} N")
    for level in LEVELS:
        q = noisy.q.copy()
        q[:, 0:3] = planted_root(noisy.body, q, up, motion.fps, level=level)
        z, ma = com_path(noisy.body, q, up, motion.fps)
        lines.append(com_line(f"start, root planted by the {level}", z, ma, z_ref, ma_ref))
    return lines


def seed_lines(clean: Motion, name: str, variant: str, seeds: Sequence[int]) -> list[str]:
    """The start plane of the world-frame case for each corpus seed."""
    from problems.mocap.kinematic_fit import fit_motion
    from problems.smooth.corpus import build_clip
    from problems.smooth.smoother import INIT_SMOOTHNESS_S
    lines = []
    for seed in seeds:
        motion = build_clip(clean, name, variant, seed).motion
        fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
        lines.append(plane_line(f"seed {seed}", fit.body, fit.q, motion))
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    from problems.mocap.motion_file import read_motion
    from problems.smooth.corpus import CLEAN_CLIPS, DATA_DIR, VARIANTS, build_clip
    parser = Parser(prog="python -m problems.smooth.start_check", description=__doc__.splitlines()[0])
    parser.add_argument("--case", required=True, help="corpus case, e.g. deepmimic_jump-global")
    parser.add_argument("--seeds", default="",
                        help="comma-separated corpus seeds (world-frame case): the start plane of each")
    args = parser.parse_args(argv)
    name, _, variant = args.case.rpartition("-")
    if name not in CLEAN_CLIPS or variant not in VARIANTS:
        parser.error(f"unknown case {args.case!r} (clips {', '.join(CLEAN_CLIPS)}; variants {', '.join(VARIANTS)})")
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    except ValueError:
        parser.error(f"--seeds must be comma-separated integers, got {args.seeds!r}")
    if any(s < 0 for s in seeds) or (seeds and variant != "global"):
        parser.error("--seeds takes integers >= 0, on a -global case")
    clean = read_motion(DATA_DIR / f"{name}.h5")
    motion = build_clip(clean, name, variant, 0).motion
    print(f"{args.case} (seed 0, {motion.n_frames} frames at {motion.fps:g} Hz): the smoother's start against "
          "the clean clip", flush=True)
    for line in (relative_lines(motion) if motion.root_relative else world_lines(motion)):
        print(line, flush=True)
    for line in seed_lines(clean, name, variant, seeds):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
