"""A measured feet/ground lever on one WHOLE corpus case, beside the default (session 13).

Solves the case as the corpus evaluation does (``python -m problems.smooth.evaluation --rate 60
--threads 1``: ``problems.smooth.case_solve.solve``, SmoothOptions(rate_hz=60, threads=1) with the
smoother's default Weights, scalar fields replaced by ``--weight NAME=VALUE``, 30 Hz units), prints
the evaluation's metrics of the result, the start plane's and the result plane's tilts (deg from the
file's up), the skate split by load (``foot_compare.result_skate_by_phase``), every energy term, and
beside them the DEFAULT row of the same case from a corpus run's ``clips/CASE.json`` (``--default``,
the run of the same code: 53f68c3's corpus run; the smoother at one thread is deterministic, so the
default solve is not repeated). The result is pickled to ``--pickle`` if given (for the timelines).

usage: python results/smooth_feet/53f68c3/lever_case.py CASE [--default RUN/clips/CASE.json]
       [--weight NAME=VALUE ...] [--pickle OUT.pkl]
"""
import argparse
import json
import math
import pickle
import time
from pathlib import Path

import numpy as np

from problems.common.cli import name_values
from problems.contact.data import tilt_angles
from problems.smooth import case_solve, foot_compare, metrics
from problems.smooth.ground import sole_plane
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth.smoother import INIT_SMOOTHNESS_S

KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct")


def tilt_deg(normal: np.ndarray, up: np.ndarray) -> float:
    """Angle (deg) of a plane normal from the file's up."""
    return math.degrees(math.acos(float(np.clip(np.asarray(normal) @ up / np.linalg.norm(normal), -1, 1))))


def default_row(path: Path) -> dict:
    """The smoother row of a corpus run's clips/CASE.json."""
    rows = [r for r in json.loads(path.read_text())["rows"] if r["method"] == "smoother"]
    return rows[0]


def fmt(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case")
    parser.add_argument("--default", type=Path)
    parser.add_argument("--weight", action="append", metavar="NAME=VALUE")
    parser.add_argument("--pickle", type=Path)
    args = parser.parse_args()
    weights = name_values(args.weight, "--weight")
    clip = case_solve.build_case(args.case)
    m = clip.motion
    up = np.asarray(m.up, float)
    fit = fit_motion(m, smoothness=INIT_SMOOTHNESS_S)
    start_tilt = tilt_deg(sole_plane(fit.body, fit.q, up, m.fps)[0], up)
    wall, cpu = time.time(), time.process_time()
    result, head = case_solve.solve(clip, 60.0, 1, weights)
    wall, cpu = time.time() - wall, time.process_time() - cpu
    if args.pickle is not None:
        args.pickle.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.pickle.with_name(args.pickle.name + ".tmp")
        with open(tmp, "wb") as f:
            pickle.dump(result, f)
        tmp.replace(args.pickle)
    row = metrics.score(metrics.output_of_result(result, m), m, clip.root_relative)
    base = default_row(args.default) if args.default is not None and args.default.exists() else {}
    print(head, flush=True)
    print(f"wall {wall:.0f} s, CPU {cpu:.0f} s (shared machine); status {result.status}; "
          f"start plane tilt from up {start_tilt:.2f} deg, result plane {tilt_deg(result.ground_normal, up):.2f} deg")
    print(f"{'metric':24s} {'default':>10s} {'variant':>10s}")
    for k in KEYS:
        if k in row or k in base:
            print(f"{k:24s} {fmt(base.get(k)):>10s} {fmt(row.get(k)):>10s}")
    print(f"{'iterations':24s} {str(base.get('iterations')):>10s} {sum(s.iterations for s in result.stages):>10d}")
    print(f"{'status':24s} {str(base.get('status')):>10s} {result.status:>10s}")
    split = foot_compare.result_skate_by_phase(result, m)
    if split is not None:
        print("variant" + foot_compare.phase_line(split))
    print("variant energy: " + ", ".join(f"{k} {v:.4g}" for k, v in result.energy.items()))


if __name__ == "__main__":
    main()
