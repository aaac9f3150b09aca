"""The smoother's START plane per corpus case (the tilt prior's centre: the sole plane of the
kinematic fit, as results/smooth_feet/53f68c3/lever_case.py computes it), its tilt split forward /
sideways (deg, forward = the clean pelvis's mean horizontal travel, as feet_old_new.py splits the
result planes), beside a corpus run's result plane (RUN/arrays/CASE-accel_where.npz). No solve.

usage: python results/smooth_feet/e826a78/start_tilt.py RUN CASE [CASE ...]
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "53f68c3"))
import feet_old_new as fon  # noqa: E402

from problems.mocap.kinematic_fit import fit_motion  # noqa: E402
from problems.smooth import case_solve  # noqa: E402
from problems.smooth.ground import sole_plane  # noqa: E402
from problems.smooth.smoother import INIT_SMOOTHNESS_S  # noqa: E402


def main() -> None:
    run = Path(sys.argv[1])
    for case in sys.argv[2:]:
        m = case_solve.build_case(case).motion
        fit = fit_motion(m, smoothness=INIT_SMOOTHNESS_S)
        start = sole_plane(fit.body, fit.q, np.asarray(m.up, float), m.fps)[0]
        with np.load(run / "arrays" / f"{case}-accel_where.npz") as f:
            z = {k: f[k] for k in f.files}
        up, fwd, side = fon.directions(z)
        s = fon.tilt_parts(start, up, fwd, side)
        r = fon.tilt_parts(z["ground_normal"], up, fwd, side)
        print(f"{case}: start plane normal fwd/side {s[0]:+.2f}/{s[1]:+.2f} deg; {run.name} result {r[0]:+.2f}/{r[1]:+.2f}")


if __name__ == "__main__":
    main()
