"""The sole skate and float of one smoothed corpus case split by what the CLEAN clip does there
(issue 12 item 5; no solve: a result pickled by results/smooth_feet/a01c0d8/foot_causes/solve_case.py).

Skate (problems.smooth.metrics.foot_skate_mm: 30 Hz pairs of result sole points within 2 cm of
the result's plane at both frames): each pair by its foot's clean soles, DOWN when that clean
foot's lowest sole is within 2 cm of the true plane at both frames, UP otherwise (the truth's
foot in swing or flight); per side and state the pairs, their mean step and their part of the
metric (their summed step over all pairs; the parts add up to the metric). Float
(metrics.float_mm over the clean contact frames): the frames that make it, largest first, with
the result's lowest sole per foot and the clean clip's; and the part of the float from frames
whose result lowest sole is more than 2 cm up. Units mm.
usage: python results/smooth_feet/97023ed/foot_split.py CORPUS PICKLE CASE
"""
import pickle
import sys
from pathlib import Path

import numpy as np

from problems.mocap.motion_file import read_motion
from problems.smooth import metrics

BAND = metrics.CONTACT_HEIGHT_M


def main(corpus: Path, pickled: Path, case: str) -> None:
    m = read_motion(corpus / f"{case}.h5")
    with open(pickled, "rb") as f:
        r = pickle.load(f)
    plane, truth = (np.asarray(r.ground_normal, float), float(r.ground_offset)), m.reference_ground
    n = plane[0]
    soles = metrics.result_soles(r, m)
    clean = metrics.clean_soles(m)[0]
    t30 = np.arange(0.0, (m.n_frames - 1) / m.fps + metrics.TIME_TOL_S, 1.0 / metrics.SKATE_RATE_HZ)
    S, C = metrics.sample(soles, r.fps, t30), metrics.sample(clean, m.fps, t30)
    total = metrics.foot_skate_mm(S, plane)
    rows, n_pairs = [], 0
    for side, sl in (("left", slice(0, 4)), ("right", slice(4, 8))):
        h, hc = metrics.heights(S[:, sl], plane), metrics.heights(C[:, sl], truth).min(axis=1)
        d = np.diff(S[:, sl], axis=0)
        step = 1000 * np.linalg.norm(d - (d @ n)[..., None] * n, axis=-1)
        near = (h[:-1] <= BAND) & (h[1:] <= BAND)
        down = (hc[:-1] <= BAND) & (hc[1:] <= BAND)
        for state, mask in (("DOWN", down), ("UP", ~down)):
            sel = near & mask[:, None]
            rows.append((side, state, int(sel.sum()), float(step[sel].sum())))
        n_pairs += int(near.sum())
    print(f"{case}: sole skate {total:.2f} mm over {n_pairs} pairs (30 Hz)")
    for side, state, count, summed in rows:
        mean = summed / count if count else float("nan")
        print(f"  {side:5s} clean foot {state:4s}: {count:3d} pairs, mean step {mean:6.2f}, part {summed / n_pairs:6.2f}")
    contact = metrics.clean_contact(m)
    h = metrics.heights(metrics.sample(soles, r.fps, m.t), plane)
    hc = metrics.heights(clean, truth)
    lowest = np.maximum(0.0, h.min(axis=1))
    frames = np.flatnonzero(contact)
    fl = 1000 * lowest[frames]
    print(f"  float {fl.mean():.2f} mm over {len(frames)} clean contact frames; frames with the result's lowest sole "
          f"> 2 cm up: {(fl > 20).sum()}, their part {fl[fl > 20].sum() / len(frames):.2f}")
    for k in frames[np.argsort(-fl)][:10]:
        print(f"   frame {k:3d} t {m.t[k]:.2f}: part {1000 * lowest[k] / len(frames):5.2f} | result lowest L "
              f"{1000 * h[k, :4].min():6.1f} R {1000 * h[k, 4:].min():6.1f} | clean L {1000 * hc[k, :4].min():6.1f} "
              f"R {1000 * hc[k, 4:].min():6.1f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3])
