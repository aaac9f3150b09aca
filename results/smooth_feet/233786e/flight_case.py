"""A measured option, not a default: a pelvis-relative corpus case smoothed from a start that FLIES
where the track's own take-off demands it (session 16, smooth-feet).

The smoother's start root on a pelvis-relative track (``problems.smooth.root.planted_root``) puts
the lower foot on the ground at every frame, so a jump's flight starts grounded and the result
stays near it (results/smooth_feet/97023ed). Here the start root is lifted along ``up`` by a
ballistic lift u (T,) m computed from the OBSERVED track, no clean data:

* c(t): the pelvis's height over the lowest observed foot joint (heel, toe, mtp, ankle) along
  ``up``, i.e. the pelvis height if that joint stood on the ground (m; frames without a foot
  joint interpolated), low-passed by a zero-lag Butterworth (order 2 each way) at ``--cutoff`` Hz;
* the body leaves the ground only where staying on it would need the ground to PULL: forward in
  time z(t+1) = max(c(t+1), 2 z(t) - z(t-1) - g / fps^2) (a ballistic step when its prediction is
  above the planted height, contact otherwise; landing where the parabola meets c again), z = c
  at the first two frames; u = z - c >= 0.

The smoother is ``case_solve.solve`` (SmoothOptions(rate_hz=60, threads=1), the evaluation's
options) with ``problems.smooth.smoother.planted_root`` wrapped to add u; ``--weight NAME=VALUE``
changes one Weights field as the evaluation's ``--weight`` does. Prints the lift's flights, the
start's lift against the clean clip's (pelvis over its planted height, less its median), the
result's metrics beside the default row (``--default RUN/clips/CASE.json``, the committed corpus
run of the same smoother at one thread, deterministic), the skate by phase, and pickles the
result to ``--pickle`` for results/smooth_feet/e826a78/timeline.py.

``--cutoff 0`` keeps the smoother's own start (no lift), to measure a ``--weight`` alone.

usage: python results/smooth_feet/233786e/flight_case.py CASE [--cutoff 6] [--weight NAME=VALUE]
       [--default RUN/clips/CASE.json] [--pickle OUT.pkl]
"""
import argparse
import json
import math
import pickle
import time
from pathlib import Path

import numpy as np
from scipy.signal import butter, filtfilt

from problems.smooth import case_solve, foot_compare, metrics, smoother

G = 9.81
FOOT_KEYS = ("heel", "toe", "mtp", "ankle")
KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct")


def fmt(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3f}"


def planted_height(positions: np.ndarray, names: list[str], up: np.ndarray) -> np.ndarray:
    """(T,) m: the pelvis's height over the lowest present foot joint along ``up`` (NaN-free)."""
    pelvis = names.index("pelvis")
    feet = [i for i, n in enumerate(names) if any(k in n for k in FOOT_KEYS)]
    rel = (positions[:, feet] - positions[:, pelvis : pelvis + 1]) @ up
    ok = ~np.all(np.isnan(rel), axis=1)
    c = np.full(len(rel), np.nan)
    c[ok] = -np.nanmin(rel[ok], axis=1)
    return np.interp(np.arange(len(c)), np.flatnonzero(ok), c[ok])


def ballistic(c: np.ndarray, fps: float) -> tuple[np.ndarray, list[tuple[int, int, float, float]]]:
    """(z (T,) m, flights [(take-off frame, landing frame, take-off speed m/s, largest lift mm)])."""
    z, g, flights, cur = c.copy(), G / fps ** 2, [], None
    for t in range(1, len(c) - 1):
        b = 2 * z[t] - z[t - 1] - g
        if b > c[t + 1]:
            cur = cur or [t, (z[t] - z[t - 1]) * fps, 0.0]
            z[t + 1], cur[2] = b, max(cur[2], 1000 * (b - c[t + 1]))
        else:
            z[t + 1] = c[t + 1]
            if cur is not None:
                flights.append((cur[0], t, cur[1], cur[2]))
                cur = None
    if cur is not None:
        flights.append((cur[0], len(c) - 1, cur[1], cur[2]))
    return z, flights


def lift(motion, cutoff_hz: float) -> tuple[np.ndarray, list]:
    """The ballistic lift u (T,) m of the observed track (module docstring) and its flights."""
    up = np.asarray(motion.up, float)
    c = planted_height(np.asarray(motion.positions, float), list(motion.names), up)
    b, a = butter(2, cutoff_hz / (motion.fps / 2))
    c = filtfilt(b, a, c)
    z, flights = ballistic(c, motion.fps)
    return z - c, flights


def clean_lift(motion) -> np.ndarray:
    """(T,) m: the clean clip's pelvis height over its planted height, less the median."""
    up = np.asarray(motion.reference_ground[0], float)
    ref = np.asarray(motion.reference_positions, float)
    names = list(motion.names)
    true = ref[:, names.index("pelvis")] @ up - planted_height(ref, names, up)
    return true - np.median(true)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case")
    parser.add_argument("--cutoff", type=float, default=6.0)
    parser.add_argument("--weight", action="append", default=[])
    parser.add_argument("--default", type=Path)
    parser.add_argument("--pickle", type=Path)
    args = parser.parse_args()
    clip = case_solve.build_case(args.case)
    m = clip.motion
    if not clip.root_relative:
        raise SystemExit(f"{args.case}: not a pelvis-relative case")
    if args.cutoff > 0:
        u, flights = lift(m, args.cutoff)
    else:  # --cutoff 0: the smoother's own start (a Weights lever alone)
        u, flights = np.zeros(m.n_frames), []
    true = clean_lift(m)
    print(f"{args.case}: ballistic lift at {args.cutoff:g} Hz, flights (take-off, landing frame, speed m/s, "
          f"largest lift mm): " + ", ".join(f"({a}, {b}, {v:.2f}, {h:.0f})" for a, b, v, h in flights))
    print(f"  lift RMS error against the clean clip's {1000 * np.sqrt(np.mean((u - true) ** 2)):.1f} mm "
          f"(no lift: {1000 * np.sqrt(np.mean(true ** 2)):.1f}); largest {1000 * u.max():.0f} mm "
          f"(clean {1000 * true.max():.0f})")
    original = smoother.planted_root

    def lifted_root(body, q, up, fps, **kwargs):
        root = original(body, q, up, fps, **kwargs)
        if len(root) != len(u):
            raise RuntimeError(f"planted_root on {len(root)} frames, lift has {len(u)}")
        return root + u[:, None] * np.asarray(up, float)

    smoother.planted_root = lifted_root
    weights = {k: float(v) for k, v in (w.split("=", 1) for w in args.weight)}
    wall, cpu = time.time(), time.process_time()
    result, head = case_solve.solve(clip, 60.0, 1, weights or None)
    wall, cpu = time.time() - wall, time.process_time() - cpu
    if args.pickle is not None:
        tmp = args.pickle.with_name(args.pickle.name + ".tmp")
        with open(tmp, "wb") as f:
            pickle.dump(result, f)
        tmp.replace(args.pickle)
    row = metrics.score(metrics.output_of_result(result, m), m, clip.root_relative)
    base = {}
    if args.default is not None and args.default.exists():
        base = [r for r in json.loads(args.default.read_text())["rows"] if r["method"] == "smoother"][0]
    print(head, flush=True)
    print(f"wall {wall:.0f} s, CPU {cpu:.0f} s (shared machine); status {result.status}")
    print(f"{'metric':24s} {'default':>10s} {'flight start':>12s}")
    for k in KEYS:
        if k in row or k in base:
            print(f"{k:24s} {fmt(base.get(k)):>10s} {fmt(row.get(k)):>12s}")
    split = foot_compare.result_skate_by_phase(result, m)
    print("skate by phase (flight start): " + ("n/a" if split is None else "; ".join(
        f"{k}: " + ", ".join(f"{kk} {fmt(vv)}" for kk, vv in v.items()) for k, v in split.items())))


if __name__ == "__main__":
    main()
