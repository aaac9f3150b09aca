"""The clean clip's own skate pairs (30 Hz, the metric's 2 cm band) of a corpus case's clean track:
per foot and pair, the foot's lowest sole (the clean track's kinematic fit,
problems.smooth.metrics.clean_soles) over the true plane at both frames and the in-plane steps
(mm) of its sole points in the band.  usage: python results/smooth_feet/a01c0d8/foot_causes/clean_stance.py CORPUS CASE"""
import sys
from pathlib import Path

import numpy as np

from problems.mocap.motion_file import read_motion
from problems.smooth import metrics

m = read_motion(Path(sys.argv[1]) / f"{sys.argv[2]}.h5")
plane = m.reference_ground
n = np.asarray(plane[0])
t30 = np.arange(0, (m.n_frames - 1) / m.fps + 1e-9, 1 / 30)
soles = metrics.sample(metrics.clean_soles(m)[0], m.fps, t30)
for side, sl in (("left", slice(0, 4)), ("right", slice(4, 8))):
    h = metrics.heights(soles[:, sl], plane)
    d = np.diff(soles[:, sl], axis=0)
    step = 1000 * np.linalg.norm(d - (d @ n)[..., None] * n, axis=-1)
    for k in range(len(step)):
        near = (h[k] <= 0.02) & (h[k + 1] <= 0.02)
        if near.any():
            print(f"{side:5s} {k:2d} lowest {1000 * h[k].min():6.1f} -> {1000 * h[k + 1].min():6.1f} mm, "
                  f"steps {np.round(step[k][near], 1)}")
