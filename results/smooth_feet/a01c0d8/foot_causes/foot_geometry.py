"""Foot geometry that problems.mocap.lengths estimates from each corpus track against the same
estimate on its clean clip (mm): ankle height, the heel / toe / mtp landmarks' height above the
sole at rest, foot length.  usage: python results/smooth_feet/a01c0d8/foot_causes/foot_geometry.py CORPUS"""
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from problems.mocap.lengths import estimate_lengths
from problems.mocap.motion_file import read_motion

KEYS = ("ankle_height", "heel_height", "toe_height", "mtp_height", "foot")
print("case: key noisy/clean (mm; nan: no estimate, the landmark is on the sole)")
for path in sorted(Path(sys.argv[1]).glob("*.h5")):
    m = read_motion(path)
    clean = replace(m, positions=np.asarray(m.reference_positions), confidence=None, root_relative=False)
    a, b = estimate_lengths(m), estimate_lengths(clean)
    print(f"{path.stem:32s} " + " ".join(f"{k} {1000 * a.get(k, np.nan):.0f}/{1000 * b.get(k, np.nan):.0f}" for k in KEYS))
