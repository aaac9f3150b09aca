"""The sole skate of one smoothed corpus case split into time windows (no solve: a pickled
SmoothResult of the case, e.g. results/smooth_feet/233786e/flight_case.py --pickle).

Skate (problems.smooth.metrics.foot_skate_mm: 30 Hz pairs of result sole points within 2 cm of
the result's plane at both frames): each 30 Hz pair is put in the window holding its first frame;
per window and foot: the qualifying point-pairs, their mean step (mm), their part of the metric
(their summed step over all qualifying point-pairs of the clip: the parts add up to the metric),
the part from LOADED pairs (the result's vertical GRF on that foot > 20 N at the pair's first
frame) and, per window, the clean clip's lowest sole over the true plane (mm, min / max over the
window, both feet) and the result's pelvis height over its plane less the clean one over the true
plane (mm, mean; on a pelvis-relative case the body's placement is the smoother's).
usage: python results/smooth_feet/233786e/skate_windows.py PICKLE CASE T0 T1 [T2 ...]   (window edges, s)
"""
import pickle
import sys
from pathlib import Path

import numpy as np

from problems.smooth import case_solve, metrics

BAND = metrics.CONTACT_HEIGHT_M
LOADED_N = metrics.PLATE_THRESHOLD_N


def main(pickled: Path, case: str, edges: list[float]) -> None:
    m = case_solve.build_case(case).motion
    with open(pickled, "rb") as f:
        r = pickle.load(f)
    plane, truth = (np.asarray(r.ground_normal, float), float(r.ground_offset)), m.reference_ground
    n = plane[0]
    t30 = np.arange(0.0, (m.n_frames - 1) / m.fps + metrics.TIME_TOL_S, 1.0 / metrics.SKATE_RATE_HZ)
    S = metrics.sample(metrics.result_soles(r, m), r.fps, t30)
    C = metrics.sample(metrics.clean_soles(m)[0], m.fps, t30)
    total = metrics.foot_skate_mm(S, plane)
    grf = {side: metrics.sample(np.nan_to_num(np.asarray(r.grf[side], float)) @ n, r.fps, t30)
           for side in ("left", "right")}
    pelvis = list(r.joint_names).index("pelvis")
    dz = 1000 * (metrics.heights(metrics.sample(np.asarray(r.joints)[:, pelvis], r.fps, t30), plane)
                 - metrics.heights(metrics.sample(np.asarray(m.reference_positions)[:, m.names.index("pelvis")],
                                                  m.fps, t30), truth))
    parts, n_pairs = [], 0
    for side, sl in (("left", slice(0, 4)), ("right", slice(4, 8))):
        h = metrics.heights(S[:, sl], plane)
        d = np.diff(S[:, sl], axis=0)
        step = 1000 * np.linalg.norm(d - (d @ n)[..., None] * n, axis=-1)
        near = (h[:-1] <= BAND) & (h[1:] <= BAND)
        loaded = grf[side][:-1] > LOADED_N
        parts.append((side, near, step, loaded))
        n_pairs += int(near.sum())
    hc = metrics.heights(C, truth).min(axis=1)
    print(f"{case}: sole skate {total:.2f} mm over {n_pairs} point-pairs (30 Hz); windows in s")
    for a, b in zip(edges[:-1], edges[1:]):
        w = (t30[:-1] >= a - metrics.TIME_TOL_S) & (t30[:-1] < b - metrics.TIME_TOL_S)
        cw = (t30 >= a - metrics.TIME_TOL_S) & (t30 < b - metrics.TIME_TOL_S)
        line = [f"  {a:.2f}-{b:.2f} s: clean lowest sole {1000 * hc[cw].min():6.1f} .. {1000 * hc[cw].max():6.1f} mm, "
                f"pelvis res - clean {np.nanmean(dz[cw]):+7.1f} mm |"]
        for side, near, step, loaded in parts:
            sel = near & w[:, None]
            summed = step[sel].sum()
            lo = step[sel & loaded[:, None]].sum()
            mean = summed / sel.sum() if sel.sum() else float("nan")
            line.append(f" {side} {sel.sum():3d} pairs, step {mean:5.1f}, part {summed / n_pairs:5.2f} (loaded {lo / n_pairs:5.2f})")
        print("".join(line))


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2], [float(x) for x in sys.argv[3:]])
