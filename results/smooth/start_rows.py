"""Recompute a corpus run's ``start`` rows with the smoother's start as it is now (no solve).

usage: python results/smooth/start_rows.py RUN [CASE ...]
RUN: a corpus run directory (``clips/CASE.json``, ``arrays/CASE-accel_where.npz``); CASE: its cases
(default every clip record). For each case the corpus clip is rebuilt (seed 0, whole, as the
evaluation builds it) and its ``start`` row computed by :func:`problems.smooth.evaluation.reference_rows`
(the 3 Hz kinematic fit with the smoother's default whole-foot gap fill, 346ec22); it replaces the
record's ``start`` row (atomically), and the ``start`` joints of the case's accel_where arrays are
replaced by the same fit's (atomically), so ``python -m problems.smooth.accel_where --load`` reprints
with it. The smoother's, the baselines', the input's and the clean rows are not touched. Prints per case
the start's MPJPE and acceleration error old -> new. Then rerun ``evaluation --replot`` on RUN.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from problems.common.atomic import atomic_path
from problems.smooth.case_solve import build_case
from problems.smooth.cases import read_record, write_record
from problems.smooth.evaluation import reference_rows
from problems.smooth.metrics import joints_by_name, kinematic_output
from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions


def restart(run: Path, case: str) -> str:
    """Replace ``case``'s start row and start joints in ``run``; the old -> new line."""
    path = run / "clips" / f"{case}.json"
    record = read_record(path)
    if record is None:
        raise SystemExit(f"error: no clip record {path}")
    clip = build_case(case)
    new = next(r for r in reference_rows(clip) if r["method"] == "start")
    k = next(i for i, r in enumerate(record["rows"]) if r["method"] == "start")
    old = record["rows"][k]
    record["rows"][k] = new
    write_record(path, record)
    line = (f"{case}: start MPJPE {old['mpjpe_mm']:.2f} -> {new['mpjpe_mm']:.2f} mm, accel {old['accel_mm']:.2f} -> "
            f"{new['accel_mm']:.2f} mm/frame^2")
    npz = run / "arrays" / f"{case}-accel_where.npz"
    if npz.is_file():
        arrays = dict(np.load(npz))
        m = clip.motion
        start = joints_by_name(kinematic_output(m, INIT_SMOOTHNESS_S, SmoothOptions().fill_foot_gaps),
                               tuple(arrays["names"]), m.t)
        moved = float(np.nanmax(np.abs(start - arrays["start"])))
        arrays["start"] = start
        with atomic_path(npz) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
        line += f"; accel_where start joints moved by at most {1e3 * moved:.1f} mm"
    return line


def main(argv: list[str]) -> int:
    """Recompute and print (module docstring)."""
    if not argv:
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    run = Path(argv[0])
    cases = argv[1:] or sorted(p.stem for p in (run / "clips").glob("*.json"))
    print(f"# python results/smooth/start_rows.py {' '.join(argv)} (no solve; fill_foot_gaps "
          f"{SmoothOptions().fill_foot_gaps})")
    for case in cases:
        print(restart(run, case), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
