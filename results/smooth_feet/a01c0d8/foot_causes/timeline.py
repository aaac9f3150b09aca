"""Per 30 Hz frame of a pickled result (solve_case.py) and its corpus case: each foot's vertical
GRF (body weights), lowest sole height over the result's plane and the in-plane steps of its sole
points within 2 cm (the skate metric's pairs), beside the clean clip's lowest sole over the true
plane; then, over the clean clip's contact frames (the float metric's), both feet's lowest soles.
usage: python results/smooth_feet/a01c0d8/foot_causes/timeline.py CORPUS PICKLE CASE"""
import pickle
import sys
from pathlib import Path

import numpy as np

from problems.mocap.motion_file import read_motion
from problems.smooth import metrics

m = read_motion(Path(sys.argv[1]) / f"{sys.argv[3]}.h5")
r = pickle.load(open(sys.argv[2], "rb"))
plane, truth = (r.ground_normal, r.ground_offset), m.reference_ground
n = np.asarray(plane[0])
weight = r.mass_kg * metrics.G
clean = metrics.clean_soles(m)[0]
t30 = np.arange(0, r.t[-1] + 1e-9, 1 / 30)
S, C = metrics.sample(metrics.result_soles(r, m), r.fps, t30), metrics.sample(clean, m.fps, t30)
print("skate pairs (30 Hz)")
for side, sl in (("left", slice(0, 4)), ("right", slice(4, 8))):
    fz = np.nan_to_num(metrics.sample(r.grf[side], r.fps, t30) @ n) / weight
    h, hc = metrics.heights(S[:, sl], plane), metrics.heights(C[:, sl], truth)
    d = np.diff(S[:, sl], axis=0)
    step = 1000 * np.linalg.norm(d - (d @ n)[..., None] * n, axis=-1)
    for k in range(len(step)):
        near = (h[k] <= 0.02) & (h[k + 1] <= 0.02)
        if near.any():
            print(f" {side:5s} {k:2d} t {t30[k]:.2f} GRF {fz[k]:4.2f} BW | result lowest {1000 * h[k].min():6.1f} mm, "
                  f"steps {np.round(step[k][near], 1)} | clean lowest {1000 * hc[k].min():6.1f}")
print("float frames (clean contact, clip rate)")
h = metrics.heights(metrics.sample(metrics.result_soles(r, m), r.fps, m.t), plane)
hc = metrics.heights(clean, truth)
contact = metrics.clean_contact(m)
for k in np.flatnonzero(contact):
    print(f" {k:2d} t {m.t[k]:.2f} result lowest L {1000 * h[k, :4].min():6.1f} R {1000 * h[k, 4:].min():6.1f} | "
          f"clean lowest L {1000 * hc[k, :4].min():6.1f} R {1000 * hc[k, 4:].min():6.1f}")
print(f"float {1000 * np.mean(np.maximum(0, h.min(axis=1)[contact])):.2f} mm over {contact.sum()} contact frames")
