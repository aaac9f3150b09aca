"""The ground offset error of a smoothed pelvis-relative corpus case (problems.smooth.metrics.
ground_offset_error_mm: mean over frames of |pelvis height over the result's plane - clean
pelvis height over the true plane|) split by the clean clip's contact (metrics.clean_contact):
its part from the clean contact frames and from the truth's flight frames, and the signed mean
error in each (mm; no solve: a result pickled by solve_pickle.py).
usage: python results/smooth_feet/97023ed/offset_split.py CORPUS PICKLE CASE
"""
import pickle
import sys
from pathlib import Path

import numpy as np

from problems.mocap.motion_file import read_motion
from problems.smooth import metrics


def main(corpus: Path, pickled: Path, case: str) -> None:
    m = read_motion(corpus / f"{case}.h5")
    with open(pickled, "rb") as f:
        r = pickle.load(f)
    plane, truth = (np.asarray(r.ground_normal, float), float(r.ground_offset)), m.reference_ground
    pelvis = list(r.joint_names).index("pelvis")
    est = metrics.heights(metrics.sample(np.asarray(r.joints)[:, pelvis], r.fps, m.t), plane)
    true = metrics.heights(np.asarray(m.reference_positions)[:, m.names.index("pelvis")], truth)
    err = 1000 * (est - true)
    contact = metrics.clean_contact(m)
    print(f"{case}: ground offset error {np.mean(np.abs(err)):.2f} mm over {len(err)} frames")
    for label, mask in (("clean contact", contact), ("clean flight", ~contact)):
        print(f"  {label:13s}: {mask.sum():3d} frames, part {np.abs(err[mask]).sum() / len(err):6.2f} mm, "
              f"signed mean {err[mask].mean():+7.1f}, largest {err[mask][np.argmax(np.abs(err[mask]))]:+7.1f}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3])
