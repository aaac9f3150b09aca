"""What sets a corpus case's estimated plane tilt (and, tied to it, gravity) from committed arrays (no solve).

usage: python results/smooth/gravity_margin/gravity_margin.py RUN CASE [RUN ...]
RUN: a corpus run directory, or REV:results/smooth/<run> (read with git show); CASE: a corpus case.
Reads each run's ``arrays/CASE-accel_where.npz`` (:func:`problems.smooth.accel_where.arrays_of`:
joint positions in m, world frame, of the clean clip, the observed track (NaN where dropped), the
smoother's start and result; the estimated ground normal and gravity; per-foot GRF in N).
Prints per run:

* the plane's tilt from the true normal (deg) split into its fore-aft part (along the pelvis's
  horizontal travel, first to last frame) and its lateral part (across it), and gravity's angle
  from -normal;
* per foot (heel, toe, mtp, ankle markers): the frames the result loads (GRF > 1 N), of them
  the frames where the observed track lacks the whole foot (the corpus's whole-foot gap), and
  the mean lateral position and height (mm, along the true normal) of the markers over the loaded
  frames, for the result, the start and the clean clip (the clean over its own contact frames);
  the result's and the start's ankle height on the loaded frames inside and outside the gap;
* the lateral slope the two feet imply: (mean ankle height left - right) / (mean lateral
  position left - right) over each one's loaded frames, in deg, against the plane's lateral part.
"""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
MARKERS = ("heel", "toe", "mtp", "ankle")
SIDES = (("l", "left"), ("r", "right"))


def load(run: str, case: str) -> dict[str, np.ndarray]:
    """The case's accel_where arrays of ``run`` (module docstring)."""
    rel = f"arrays/{case}-accel_where.npz"
    if ":" in run:
        blob = subprocess.run(["git", "-C", str(ROOT), "show", f"{run}/{rel}"], capture_output=True, check=True).stdout
        return dict(np.load(io.BytesIO(blob)))
    return dict(np.load(Path(run) / rel))


def deg(x: float) -> float:
    """Radians to degrees."""
    return float(np.degrees(x))


def lines(run: str, case: str) -> list[str]:
    """The printed lines of one run (module docstring)."""
    d = load(run, case)
    names = [str(n) for n in d["names"]]
    up, n = d["true_normal"], d["ground_normal"]
    pelvis = d["result"][:, names.index("pelvis")]
    travel = pelvis[-1] - pelvis[0]
    fore = travel - (travel @ up) * up
    fore /= np.linalg.norm(fore)
    side = np.cross(up, fore)
    tilt = deg(np.arccos(np.clip(n @ up, -1.0, 1.0)))
    out = [f"{run} {case}: plane {tilt:.3f} deg from the true normal: fore-aft {deg(np.arcsin(n @ fore)):+.3f}, "
           f"lateral {deg(np.arcsin(n @ side)):+.3f} deg (normal's components along the travel / across it, "
           f"+: the normal leans that way, the plane descends that way); gravity vs -normal {deg(np.arccos(np.clip(-d['gravity'] @ n, -1.0, 1.0))):.3f} deg"]
    ankle = {}
    for s, word in SIDES:
        idx = [names.index(f"{s}_{m}") for m in MARKERS]
        loaded = d[f"grf_{word}"] > 1.0
        gap = np.all(np.isnan(d["observed"][:, idx, 0]), axis=1)
        out.append(f"  {word}: loaded {loaded.sum()} of {len(loaded)} frames, {np.sum(loaded & gap)} of them in the "
                   f"whole-foot gap ({gap.sum()} gap frames); clean contact {d[f'clean_contact_{word}'].sum()} frames")
        for label, mask in (("result", loaded), ("start", loaded), ("clean", d[f"clean_contact_{word}"])):
            points = d[label][mask][:, idx]
            heights = 1000.0 * (points @ up).mean(axis=0)
            out.append(f"    {label:6s} lateral {1000.0 * (points @ side).mean():7.1f} mm, height "
                       + " ".join(f"{m} {h:5.1f}" for m, h in zip(MARKERS, heights)) + " mm")
            ankle.setdefault(label, []).append(((points[:, -1] @ side).mean(), (points[:, -1] @ up).mean()))
        for label in ("result", "start"):
            parts = [f"{name} {1000.0 * (d[label][m][:, idx[-1]] @ up).mean():5.1f} mm ({m.sum()} frames)"
                     for name, m in (("in the gap", loaded & gap), ("outside it", loaded & ~gap)) if m.any()]
            out.append(f"    {label:6s} ankle height on loaded frames " + ", ".join(parts))
    for label, ((yl, zl), (yr, zr)) in ankle.items():
        out.append(f"  {label:6s}: ankle height left - right {1000.0 * (zl - zr):+.1f} mm over {1000.0 * (yl - yr):+.1f} "
                   f"mm lateral: slope {deg(np.arctan((zl - zr) / (yl - yr))):+.3f} deg")
    return out


def main(argv: list[str]) -> int:
    """Print the lines of every run (module docstring)."""
    if len(argv) < 2:
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    case, runs = argv[1], [argv[0], *argv[2:]]
    print(f"# python results/smooth/gravity_margin/gravity_margin.py {' '.join(argv)} (no solve)")
    for run in runs:
        print("\n".join(lines(run, case)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
