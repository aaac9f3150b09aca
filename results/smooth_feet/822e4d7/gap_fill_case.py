"""One WHOLE corpus case smoothed as the corpus evaluation smooths it, with the kinematic fit's
whole-foot gaps filled from the other leg (``problems.mocap.gap_fill.fill_gaps``; measured as an
option in session 15, the smoother's default since 8eca87a: run this in a clone of code BEFORE
8eca87a with 752be94's gap_fill / kinematic_fit, as gap_fill_job.sh's CLONE was (e3fcd36 + 752be94);
at 8eca87a or later the smoother fills by itself and this wrapper would fill a second time).

The smoother (``case_solve.solve``: SmoothOptions(rate_hz=60, threads=1), default Weights) is run
with ``problems.smooth.smoother.fit_motion`` wrapped so that its 3 Hz fit (the stages' start and
the pose prior's target) is the gap-filled refit. Prints the evaluation's metrics of the result,
the foot skate split by load (``foot_compare.result_skate_by_phase``), the fit's facts in the gap
(filled gaps, the fit's all-joint MPJPE and the gap foot's joint error against the clean clip,
before and after the fill) and, with ``--default RUN/clips/CASE.json`` (the corpus run of the
same code, whose smoother at one thread is deterministic), the default row beside it. The
result is pickled to ``--pickle`` if given.

usage: python results/smooth_feet/822e4d7/gap_fill_case.py CASE [--default RUN/clips/CASE.json] [--pickle OUT.pkl]
"""
import argparse
import json
import math
import pickle
import time
from pathlib import Path

import numpy as np

from problems.mocap import gap_fill
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth import case_solve, foot_compare, metrics, smoother

KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct")


def fmt(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3f}"


def fit_facts(clip, fit, label: str) -> str:
    """The fit's all-joint MPJPE (mm) and the gap foot's heel/toe/mtp error in the gap (mm); on a
    pelvis-relative case both relative to the pelvis (not rotated: the track's own orientation)."""
    m = clip.motion
    P = fit.landmarks()
    names = list(fit.body.landmark_names)
    cols = [names.index(n) for n in m.names]
    clean = m.reference_positions
    P = P[:, cols]
    if clip.root_relative:  # a pelvis-relative track's fit is in the pelvis's frame: compare pelvis-relative
        pelvis = list(m.names).index("pelvis")
        P, clean = P - P[:, pelvis : pelvis + 1], clean - clean[:, pelvis : pelvis + 1]
    err = np.linalg.norm(P - clean, axis=2)
    side, first, n = clip.foot_gap
    foot = [list(m.names).index(f"{side}_{k}") for k in ("heel", "toe", "mtp")]
    return (f"{label}: all-joint MPJPE {1000 * err.mean():.2f} mm, gap foot ({side}, frames {first}-{first + n - 1}) "
            f"heel/toe/mtp error {1000 * err[first:first + n][:, foot].mean():.1f} mm")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case")
    parser.add_argument("--default", type=Path)
    parser.add_argument("--pickle", type=Path)
    args = parser.parse_args()
    clip = case_solve.build_case(args.case)
    facts = []

    def filled_fit(motion, **kwargs):
        fit = fit_motion(motion, **kwargs)
        refit, filled = gap_fill.fill_gaps(motion, fit, kwargs["smoothness"])
        facts.extend([fit_facts(clip, fit, "fit"), fit_facts(clip, refit, "gap-filled fit"),
                      "filled gaps: " + (", ".join(f"{g.side} frames {g.first}-{g.stop - 1} from the other leg "
                                                   f"{g.lag} frames earlier (knee r {g.correlation:.3f})"
                                                   for g in filled) or "none")])
        return refit

    smoother.fit_motion = filled_fit
    wall, cpu = time.time(), time.process_time()
    result, head = case_solve.solve(clip, 60.0, 1)
    wall, cpu = time.time() - wall, time.process_time() - cpu
    if args.pickle is not None:
        tmp = args.pickle.with_name(args.pickle.name + ".tmp")
        with open(tmp, "wb") as f:
            pickle.dump(result, f)
        tmp.replace(args.pickle)
    m = clip.motion
    row = metrics.score(metrics.output_of_result(result, m), m, clip.root_relative)
    base = {}
    if args.default is not None and args.default.exists():
        base = [r for r in json.loads(args.default.read_text())["rows"] if r["method"] == "smoother"][0]
    print(head, flush=True)
    print(f"wall {wall:.0f} s, CPU {cpu:.0f} s (shared machine); status {result.status}")
    for line in facts:
        print(line)
    print(f"{'metric':24s} {'default':>10s} {'gap fill':>10s}")
    for k in KEYS:
        if k in row or k in base:
            print(f"{k:24s} {fmt(base.get(k)):>10s} {fmt(row.get(k)):>10s}")
    split = foot_compare.result_skate_by_phase(result, m)
    print("skate by phase (gap fill): " + ("n/a" if split is None else "; ".join(
        f"{k}: " + ", ".join(f"{kk} {fmt(vv)}" for kk, vv in v.items()) for k, v in split.items())))


if __name__ == "__main__":
    main()
