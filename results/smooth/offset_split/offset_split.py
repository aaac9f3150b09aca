"""Where a corpus run's ground offset error comes from (issue 12 item 5; no solve).

``python results/smooth/offset_split/offset_split.py results/smooth/<run> [--case CASE ...]``

Per case, from the run's per-frame arrays (``arrays/<case>-accel_where.npz``: the result's joints
and ground normal at the clip's frames) and its clip record (``clips/<case>.json``):

* the result's plane offset d (m), which the arrays do not hold, recovered from the result's own sole
  points (:func:`result_soles`: the smoother's body, the lengths
  :func:`problems.mocap.lengths.estimate_lengths` gives the corpus input, fitted to the result's
  joints without smoothing, gate or robust loss, so its landmarks reproduce the joints; the largest
  miss is printed) as the offset at which their penetration is the record's ``penetration_sole_mm``
  (:func:`offset_from_penetration`; penetration grows with d); checked by recomputing the record's
  ``float_sole_mm`` and ``ground_offset_mm`` from it (:func:`offset_error_mm`); the clean contact
  frames are :func:`problems.smooth.metrics.clean_contact`'s;
* the offset error per frame e_k = h_est(p_k) - h_true(c_k) (mm; p = the result's pelvis on a
  pelvis-relative case, the clean pelvis on a world-frame one, c = the clean pelvis), its mean |e|
  over contact frames and over the other frames (flight, or every foot above 2 cm), its mean;
* on every case e's split e = posture + elevation: posture = the pelvis's height above the
  lowest sole point, result minus the clean clip (its own kinematic fit's soles,
  :func:`problems.smooth.metrics.clean_soles`), the body's shape and sole depth; elevation =
  the lowest sole point's height above the plane, result (its plane) minus clean (the true
  plane): the flight path where the clean clip is off the ground. Each as its mean and mean |.|
  over contact and other frames. On a world-frame case e is the planes' difference at the clean
  pelvis alone (the split then describes the result, not e).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import math
from dataclasses import replace

from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.lengths import estimate_lengths
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth.corpus import DATA_DIR, build_clip
from problems.smooth.metrics import body_points, clean_contact, clean_soles, float_mm, heights, penetration_mm


def offset_error_mm(n: np.ndarray, d: float, truth: tuple[np.ndarray, float], at_est: np.ndarray,
                    at_true: np.ndarray) -> np.ndarray:
    """e_k (mm) = (n . at_est_k - d) - (n_true . at_true_k - d_true), points (T, 3) m."""
    return 1000.0 * (heights(at_est, (n, d)) - heights(at_true, truth))


def offset_from_penetration(soles: np.ndarray, n: np.ndarray, penetration: float) -> float:
    """The plane offset d (m) at which ``soles`` (T, P, 3) m have the penetration ``penetration``
    (mm, :func:`problems.smooth.metrics.penetration_mm`) below the plane (n, d): bisection (60 steps)
    between the lowest and the highest sole height."""
    h = soles @ n
    lo, hi = float(np.nanmin(h)), float(np.nanmax(h))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if penetration_mm(soles, (n, mid)) < penetration else (lo, mid)
    return 0.5 * (lo + hi)


def result_soles(motion: Motion, joints: np.ndarray) -> tuple[np.ndarray, float]:
    """(sole points (T, 8, 3) m, largest landmark miss m) of the smoother's body (the input's
    estimated lengths) fitted exactly to the result's ``joints`` (T, J, 3) in ``motion``'s order."""
    track = replace(motion, positions=np.asarray(joints, dtype=np.float64), confidence=None, root_relative=False)
    fit = fit_motion(track, estimate_lengths(motion), smoothness=0.0, robust_scale=math.inf, gate=None)
    landmarks, soles = body_points(fit.body, fit.q)
    idx = [fit.body.landmark_names.index(n) for n in motion.names]
    return soles, float(np.max(np.abs(landmarks[:, idx] - joints)))


def case_lines(run: Path, case: str) -> list[str]:
    """The printed lines of one case (module docstring)."""
    a = np.load(run / "arrays" / f"{case}-accel_where.npz")
    row = next(r for r in json.loads((run / "clips" / f"{case}.json").read_text())["rows"] if r["method"] == "smoother")
    clean_name, variant = case.rsplit("-", 1)
    motion = build_clip(read_motion(DATA_DIR / f"{clean_name}.h5"), clean_name, variant, 0).motion
    names = list(a["names"])
    pelvis = names.index("pelvis")
    result, clean = np.asarray(a["result"]), np.asarray(a["clean"])
    if result.shape != clean.shape or len(result) != motion.n_frames:
        raise ValueError(f"{case}: arrays of {len(result)} frames, corpus clip of {motion.n_frames}")
    n = np.asarray(a["ground_normal"], float)
    truth = (np.asarray(motion.reference_ground[0], float), float(motion.reference_ground[1]))
    contact = clean_contact(motion)
    full = np.full((motion.n_frames, len(motion.names), 3), np.nan)
    for j, name in enumerate(names):
        full[:, motion.names.index(name)] = result[:, j]
    soles, miss = result_soles(motion, full)
    low = (soles @ n).min(axis=1)                              # lowest sole point along n (m)
    d = offset_from_penetration(soles, n, row["penetration_sole_mm"])
    relative = bool(a["relative"])
    e = offset_error_mm(n, d, truth, result[:, pelvis] if relative else clean[:, pelvis], clean[:, pelvis])
    clean_low = heights(clean_soles(motion)[0], truth).min(axis=1)
    pel_res = 1000.0 * (result[:, pelvis] @ n - low)
    pel_clean = 1000.0 * (heights(clean[:, pelvis], truth) - clean_low)
    posture = pel_res - pel_clean
    elevation = 1000.0 * ((low - d) - clean_low)
    out = [f"{case} ({'pelvis-relative' if relative else 'world-frame'}, {motion.n_frames} frames, "
           f"{int(contact.sum())} in contact; body refit miss {1000 * miss:.2f} mm): recorded ground_offset_mm {row['ground_offset_mm']:.1f}, recomputed "
           f"{np.mean(np.abs(e)):.1f} (plane offset d {1000 * d:+.1f} mm recovered from the result's soles' penetration {row['penetration_sole_mm']:.2f} mm; "
           f"their float {float_mm(soles, (n, d), contact):.2f} mm, recorded {row['float_sole_mm']:.2f})",
           f"  offset error e: mean |e| contact {np.mean(np.abs(e[contact])):.1f}, other frames "
           + (f"{np.mean(np.abs(e[~contact])):.1f}" if (~contact).any() else "none")
           + f" mm; mean e {np.mean(e):+.1f} (contact {np.mean(e[contact]):+.1f}) mm; max |e| {np.max(np.abs(e)):.1f} "
           f"at frame {int(np.argmax(np.abs(e)))}",
           f"  pelvis above its lowest sole point, contact frames: result {np.mean(pel_res[contact]):.1f}, clean "
           f"{np.mean(pel_clean[contact]):.1f} mm"]
    for label, sel in (("contact", contact), ("other", ~contact)):
        if sel.any():
            out.append(f"  {label} frames ({int(sel.sum())}): posture mean {np.mean(posture[sel]):+.1f} (|.| "
                       f"{np.mean(np.abs(posture[sel])):.1f}), elevation mean {np.mean(elevation[sel]):+.1f} (|.| "
                       f"{np.mean(np.abs(elevation[sel])):.1f}) mm; lowest sole above the plane: result "
                       f"{1000 * np.mean(low[sel] - d):.1f}, clean {1000 * np.mean(clean_low[sel]):.1f} mm")
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the lines of every case asked (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--case", action="append", default=None)
    args = parser.parse_args(argv)
    if not (args.run / "arrays").is_dir():
        parser.error(f"{args.run}: no arrays/ directory")
    cases = args.case or sorted(f.name.replace("-accel_where.npz", "") for f in (args.run / "arrays").glob("*-accel_where.npz"))
    print(f"# python results/smooth/offset_split/offset_split.py {args.run}" + "".join(f" --case {c}" for c in args.case or []))
    for case in cases:
        for line in case_lines(args.run, case):
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
