"""``python -m problems.smooth.skate_floor``: why the CLEAN corpus clips already miss issue 12
item 5's foot targets (skate <= 3 mm, float <= 3 mm) under :mod:`problems.smooth.metrics`.

The skate metric (:func:`problems.smooth.metrics.foot_skate_mm`) is the mean in-plane step
per 30 Hz frame pair of every foot point within 2 cm of the plane at both frames. That band
holds two kinds of pairs, told apart here by geometry alone (no forces):

* PLANTED: the point's foot has some point within ``PLANTED_M`` (5 mm) of the plane at both
  frames, i.e. the foot stands; a step of one of its points is a slide of a standing foot
  (real slip, or a point that rolls about the foot's pivot);
* TRANSIT: the foot's lowest point is higher than that at one of the frames: a heel or toe
  passing through the band in terminal swing, at touch-down or lift-off, moving at swing
  speed: not slip, but the metric counts it.

Per clean clip (world frame, true plane ``/reference/ground``) and point set (the body's 8
sole points of the kinematic fit of the clean track, :func:`problems.smooth.metrics.clean_soles`,
as the evaluation's ``clean`` row; and the file's heel and toe landmarks, which on the
DeepMimic clips ARE the foot box's bottom edges), :func:`skate_split` gives the metric, the
planted and transit means and the transit pairs' part of the metric, and the metric with a
1 cm and a 5 mm band; :func:`float_split` the float metric
(:func:`problems.smooth.metrics.float_mm`) and the share of contact frames in which the
lowest point is more than 5 mm up. Units: mm, per 30 Hz frame pair.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.cli import BAD_INPUT, Parser
from problems.mocap.motion import Motion, MotionError
from problems.mocap.motion_file import read_motion
from problems.smooth import metrics

PLANTED_M = 0.005
"""A foot stands at a frame when its lowest point is at most this high (m) over the plane."""
BANDS_M = (0.02, 0.01, 0.005)
"""Contact bands (m) of the skate metric reported: the metric's 2 cm, and two narrower ones."""
HOVER_M = 0.005
"""A contact frame whose lowest point is higher than this (m) counts as hovering."""


def skate_split(feet: Sequence[np.ndarray], plane: tuple[np.ndarray, float]) -> dict[str, float]:
    """The skate metric of ``feet`` (one (T, P, 3) m array per foot, at 30 Hz) against
    ``plane`` (unit normal, offset m), split into planted and transit pairs (module
    docstring). Keys: ``skate_<band mm>`` the metric with each band of :data:`BANDS_M`
    (``skate_20`` is :func:`problems.smooth.metrics.foot_skate_mm`), ``planted_mm`` /
    ``transit_mm`` the mean step of each kind of pair in the 2 cm band, ``planted_pairs`` /
    ``transit_pairs`` their counts, ``transit_part_mm`` the transit pairs' summed step over
    all pairs (their part of ``skate_20``). NaN where no pair qualifies."""
    n = np.asarray(plane[0], dtype=np.float64)
    steps, heights, planted = [], [], []
    for foot in feet:
        p = np.asarray(foot, dtype=np.float64)
        h = metrics.heights(p, plane)
        d = np.diff(p, axis=0)
        steps.append(1000.0 * np.linalg.norm(d - (d @ n)[..., None] * n, axis=-1))
        heights.append(h)
        low = np.nanmin(h, axis=1) <= PLANTED_M
        planted.append(np.repeat((low[:-1] & low[1:])[:, None], p.shape[1], axis=1))
    step, h, stands = np.hstack(steps), np.hstack(heights), np.hstack(planted)
    out: dict[str, float] = {}
    for band in BANDS_M:
        near = (h[:-1] <= band) & (h[1:] <= band)
        out[f"skate_{1000 * band:.0f}"] = float(step[near].mean()) if near.any() else float("nan")
    near = (h[:-1] <= BANDS_M[0]) & (h[1:] <= BANDS_M[0])
    for name, mask in (("planted", near & stands), ("transit", near & ~stands)):
        out[f"{name}_mm"] = float(step[mask].mean()) if mask.any() else float("nan")
        out[f"{name}_pairs"] = int(mask.sum())
    out["transit_part_mm"] = float(step[near & ~stands].sum() / near.sum()) if near.any() else float("nan")
    return out


def float_split(points: np.ndarray, plane: tuple[np.ndarray, float], contact: np.ndarray) -> dict[str, float]:
    """The float metric of ``points`` (T, P, 3) m over the ``contact`` frames (T,) bool
    (:func:`problems.smooth.metrics.float_mm`), the fraction of those frames whose lowest
    point is more than :data:`HOVER_M` over the plane (``hover_share``) and the mean SIGNED
    height of that lowest point (``lowest_mm``; negative: the feet sink into the plane)."""
    lowest = np.nanmin(metrics.heights(points, plane), axis=1)[np.asarray(contact, dtype=bool)]
    return {"float_mm": metrics.float_mm(points, plane, contact),
            "hover_share": float(np.mean(lowest > HOVER_M)) if lowest.size else float("nan"),
            "lowest_mm": 1000.0 * float(np.mean(lowest)) if lowest.size else float("nan")}


def clip_floors(motion: Motion) -> dict[str, dict[str, float]]:
    """:func:`skate_split` and :func:`float_split` of a corpus clip's CLEAN track against its
    true plane, for ``"soles"`` (the 8 sole points of the clean track's kinematic fit, 4 per
    foot) and ``"markers"`` (heel and toe landmarks of each foot)."""
    clean = replace(motion, positions=np.asarray(motion.reference_positions), confidence=None, root_relative=False)
    plane = motion.reference_ground
    soles = metrics.clean_soles(clean)[0]
    marks = np.asarray(motion.reference_positions)[:, [motion.names.index(f"{s}_{e}") for s in "lr"
                                                       for e in ("heel", "toe")]]
    contact = metrics.clean_contact(motion)
    t30 = np.arange(0.0, (motion.n_frames - 1) / motion.fps + metrics.TIME_TOL_S, 1.0 / metrics.SKATE_RATE_HZ)
    out = {}
    for label, points, per_foot in (("soles", soles, 4), ("markers", marks, 2)):
        at30 = metrics.sample(points, motion.fps, t30)
        feet = [at30[:, k:k + per_foot] for k in range(0, at30.shape[1], per_foot)]
        out[label] = {**skate_split(feet, plane), **float_split(points, plane, contact)}
    return out


def floors_text(corpus: Path) -> str:
    """:func:`clip_floors` of every world-frame clip of a corpus directory, as printed lines."""
    lines = [f"clean clips vs their true plane (whole clips), skate in mm per 30 Hz pair; planted = the foot's "
             f"lowest point <= {1000 * PLANTED_M:g} mm at both frames, transit = not; hover = contact frames "
             f"with the lowest point > {1000 * HOVER_M:g} mm; lowest point = its mean signed height over the "
             f"contact frames"]
    for path in sorted(corpus.glob("*-global.h5")):
        for label, s in clip_floors(read_motion(path)).items():
            lines.append(
                f"{path.name[:-len('-global.h5')]} {label}: skate {s['skate_20']:.2f} (band 1 cm {s['skate_10']:.2f}, "
                f"5 mm {s['skate_5']:.2f}); planted {s['planted_mm']:.2f} ({s['planted_pairs']} pairs), transit "
                f"{s['transit_mm']:.2f} ({s['transit_pairs']}), transit part {s['transit_part_mm']:.2f}; float "
                f"{s['float_mm']:.2f}, hover {100 * s['hover_share']:.0f} % of contact frames, lowest point "
                f"{s['lowest_mm']:.1f} mm")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m problems.smooth.skate_floor", description=__doc__.splitlines()[0])
    p.add_argument("--corpus", required=True, type=Path, help="directory of python -m problems.smooth.corpus")
    args = p.parse_args(argv)
    if not args.corpus.is_dir() or not any(args.corpus.glob("*-global.h5")):
        print(f"error: {args.corpus}: not a corpus directory (no *-global.h5)", file=sys.stderr)
        return BAD_INPUT
    try:
        print(floors_text(args.corpus), flush=True)
    except (MotionError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return BAD_INPUT
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
