"""Gravity tied to the ground's normal at SECOND order: one whole corpus case at a chosen sigma (session 14's measurement).

``python results/smooth/gravity_tie/gravity_tie.py CASE --sigma RAD [--default RUN/clips/CASE.json]``

(6.16) ties gravity to the normal by (n . dir_g + 1)^2 / (2 sigma_g^2) ~ phi^4 / (8 sigma_g^2), quartic in
their angle phi, so the root term sets phi (``results/smooth/gravity_gap``). The tie |n x dir_g|^2 / (2 sigma^2) =
sin^2(phi) / (2 sigma^2) on world-frame tracks is in the package since 822e4d7 (``Weights.sigma_g_tie_world``, the
smoother's default 1e-4 rad); this script solves the WHOLE corpus case as the evaluation does
(``problems.smooth.case_solve.solve``: SmoothOptions(rate_hz=60, threads=1), the smoother's default Weights) with that
field set to ``--sigma`` and prints the evaluation's metrics beside the row of a corpus run (``--default``) and the
energy terms. The committed ``tie_CASE_sigma1e-4.txt`` were made in session 14, before the field existed, by the
script's first version (``git show fc7b68c:results/smooth/gravity_tie/gravity_tie.py``), which added the same term by
wrapping the stage's ``build_energy`` on e826a78's code.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from problems.smooth import case_solve, metrics

KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case")
    parser.add_argument("--sigma", type=float, required=True, help="rad: the quadratic tie's deviation")
    parser.add_argument("--default", type=Path)
    args = parser.parse_args()
    if not (math.isfinite(args.sigma) and args.sigma > 0):
        parser.error("--sigma must be a positive number of radians")
    clip = case_solve.build_case(args.case)
    m = clip.motion
    wall, cpu = time.time(), time.process_time()
    result, head = case_solve.solve(clip, 60.0, 1, {"sigma_g_tie_world": args.sigma})
    wall, cpu = time.time() - wall, time.process_time() - cpu
    row = metrics.score(metrics.output_of_result(result, m), m, clip.root_relative)
    base = {}
    if args.default is not None and args.default.exists():
        base = next(r for r in json.loads(args.default.read_text())["rows"] if r["method"] == "smoother")
    n, g = result.ground_normal, result.gravity_direction
    print(f"# python results/smooth/gravity_tie/gravity_tie.py {args.case} --sigma {args.sigma:g}"
          + (f" --default {args.default}" if args.default else ""))
    print(head, flush=True)
    print(f"wall {wall:.0f} s, CPU {cpu:.0f} s (shared machine); status {result.status}; gravity vs -normal "
          f"{math.degrees(math.acos(float(np.clip(-n @ g, -1, 1)))):.3f} deg (sigma {math.degrees(args.sigma):.4g} deg)")
    print(f"{'metric':24s} {'default':>10s} {'tie':>10s}")
    fmt = lambda v: "n/a" if not isinstance(v, (int, float)) or not math.isfinite(v) else f"{v:.3f}"  # noqa: E731
    for k in KEYS:
        if k in row or k in base:
            print(f"{k:24s} {fmt(base.get(k)):>10s} {fmt(row.get(k)):>10s}")
    print(f"{'iterations':24s} {str(base.get('iterations')):>10s} {sum(s.iterations for s in result.stages):>10d}")
    print(f"{'status':24s} {str(base.get('status')):>10s} {result.status:>10s}")
    print("tie energy: " + ", ".join(f"{k} {v:.4g}" for k, v in result.energy.items()))


if __name__ == "__main__":
    main()
