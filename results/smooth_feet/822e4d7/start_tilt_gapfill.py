"""The smoother's START plane (the tilt prior's centre: the sole plane of the 3 Hz kinematic fit)
of a corpus case with the plain fit and with the gap-filled one (``problems.mocap.gap_fill``),
tilt split forward / sideways (deg; as results/smooth_feet/e826a78/start_tilt.py) and its angle
from the true normal, beside the committed run's result plane and, if given, a pickled gap-fill
result's (gap_fill_case.py --pickle). No solve (two kinematic fits).

usage: python results/smooth_feet/822e4d7/start_tilt_gapfill.py RUN CASE [PICKLE]
"""
import math
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "53f68c3"))
import feet_old_new as fon  # noqa: E402

from problems.mocap.gap_fill import fill_gaps  # noqa: E402
from problems.mocap.kinematic_fit import fit_motion  # noqa: E402
from problems.smooth import case_solve  # noqa: E402
from problems.smooth.ground import sole_plane  # noqa: E402
from problems.smooth.smoother import INIT_SMOOTHNESS_S  # noqa: E402


def main() -> None:
    run, case = Path(sys.argv[1]), sys.argv[2]
    m = case_solve.build_case(case).motion
    up_file = np.asarray(m.up, float)
    fit = fit_motion(m, smoothness=INIT_SMOOTHNESS_S)
    filled = fill_gaps(m, fit, INIT_SMOOTHNESS_S)[0]
    with np.load(run / "arrays" / f"{case}-accel_where.npz") as f:
        z = {k: f[k] for k in f.files}
    up, fwd, side = fon.directions(z)
    planes = {"start plane, plain fit": sole_plane(fit.body, fit.q, up_file, m.fps)[0],
              "start plane, gap-filled fit": sole_plane(filled.body, filled.q, up_file, m.fps)[0],
              f"{run.name} result": z["ground_normal"]}
    if len(sys.argv) > 3:
        with open(sys.argv[3], "rb") as f:
            planes["gap-fill result"] = np.asarray(pickle.load(f).ground_normal, float)
    for name, n in planes.items():
        t = fon.tilt_parts(n, up, fwd, side)
        off = math.degrees(math.acos(float(np.clip(n @ z["true_normal"] / np.linalg.norm(n), -1, 1))))
        print(f"{case}: {name}: normal fwd/side {t[0]:+.2f}/{t[1]:+.2f} deg, {off:.2f} deg from the true normal")


if __name__ == "__main__":
    main()
