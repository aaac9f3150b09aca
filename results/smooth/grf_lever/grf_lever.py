"""One-off lever test of the OpenSim walk's GRF stance peaks (issue 12 item 5; session 12).

``python results/smooth/grf_lever/grf_lever.py --case CASE [--dforce S] [--weight NAME=VALUE]
--save F.npz``: the corpus case solved as the evaluation solves it
(:func:`problems.smooth.case_solve.solve`'s options at 60 Hz, one thread) with the foot
force-smoothness deviation ``FootTerms.sigma_dforce`` (m/s^2 per frame at 30 Hz; default 1.1 when this ran, 0.5 since 53f68c3, 0.45 since 1b1d205)
and/or a default ``Weights`` number replaced; prints the solve's summary line and
:func:`problems.smooth.grf_check.analyse`'s lines, writes grf_check's arrays to ``--save`` (a case with force plates only: elsewhere exit 2 before the solve)
(reprint with ``python -m problems.smooth.grf_check --load F.npz``) and, with ``--row F.json``, the
smoother's whole scored row (:func:`problems.smooth.metrics.score` plus clip, method, status) as
JSON, the row a corpus run's ``clips/CASE.json`` holds (for ``results/smooth/dforce_lever/whatif.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from problems.common.cli import name_values
from problems.smooth import smoother
from problems.smooth.case_solve import build_case, default_options
from problems.smooth.grf_check import analyse, arrays_of, start_lines
from problems.smooth.metrics import output_of_result, score


def main(argv: list[str] | None = None) -> int:
    """Solve, print, save (module docstring)."""
    p = argparse.ArgumentParser()
    p.add_argument("--case", required=True)
    p.add_argument("--dforce", type=float)
    p.add_argument("--weight", action="append")
    p.add_argument("--rate", type=float, default=60.0)
    p.add_argument("--save", type=Path)
    p.add_argument("--row", type=Path)
    args = p.parse_args(argv)
    clip = build_case(args.case, 0)
    if args.save is not None and clip.motion.reference_grf is None:
        print(f"error: --save: {args.case} has no force plates (grf_check's arrays need them); drop --save", file=sys.stderr)
        return 2
    options = default_options(args.rate, smoother.SmoothOptions().max_iterations, 1, name_values(args.weight, "--weight"))
    if args.dforce is not None:
        options = replace(options, contact=replace(options.contact, foot=replace(options.contact.foot, sigma_dforce=args.dforce)))
    result = smoother.smooth_motion(clip.motion, options)
    row = score(output_of_result(result, clip.motion), clip.motion, clip.root_relative)
    print(f"{args.case} sigma_dforce {options.contact.foot.sigma_dforce} weights {args.weight}: "
          + ", ".join(f"{s.rate_hz:g} Hz {s.solver_status} {s.iterations} its" for s in result.stages)
          + f"; MPJPE {row['mpjpe_mm']:.2f} mm, accel {row['accel_mm']:.2f}, skate {row['skate_sole_mm']:.2f}, "
          + f"float {row['float_sole_mm']:.2f}, ground {row['ground_angle_deg']:.2f} deg, "
          + ", ".join(f"{k} {row[k]:.3f}" for k in sorted(row) if k.startswith("grf_")), flush=True)
    if args.save is not None:
        arrays = arrays_of(clip, result)
        tmp = args.save.with_name(args.save.name + ".tmp.npz")
        np.savez(tmp, **arrays)
        tmp.replace(args.save)
    if args.row is not None:
        full = {"clip": args.case, "method": "smoother", "status": result.status, **row,
                "stages": [[s.rate_hz, s.solver_status, s.iterations] for s in result.stages]}
        tmp_row = args.row.with_name(args.row.name + ".tmp")
        tmp_row.write_text(json.dumps(full, indent=1, default=float))
        tmp_row.replace(args.row)
    for line in (analyse(arrays) + start_lines(arrays)) if args.save is not None else []:
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
