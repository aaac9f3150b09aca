"""A lead, measured without a solve: a pelvis-relative track's start (the 3 Hz kinematic fit,
root by problems.smooth.root.planted_root, which puts the lower foot on the ground at every
frame and so has no flight) lifted by the least-squares lift u (T,) m >= 0 of its root along
``up`` under which the centre of mass never falls faster than gravity (second differences at the
clip rate >= -g: the ground pushes, never pulls). Printed per relative corpus case (seed 0):
the COM path of the planted start and of the lifted one against the clean clip's 3 Hz fit
(problems.smooth.start_check's lines), and the frames lifted > 1 cm with the largest lift (mm).
usage: python results/smooth_feet/97023ed/ballistic_start.py [CASE ...]
"""
import sys

import numpy as np
from scipy.optimize import minimize

from problems.smooth import start_check
from problems.smooth.case_solve import build_case
from problems.smooth.metrics import G
from problems.smooth.root import planted_root

CASES = ("deepmimic_jump-relative", "deepmimic_run-relative", "deepmimic_walk-relative", "opensim_gait2354_walk-relative")


def least_lift(z: np.ndarray, fps: float) -> np.ndarray:
    """The lift u >= 0 (m) of least sum u^2 with second differences of z + u >= -g / fps^2."""
    T = len(z)
    D = np.zeros((T - 2, T))
    for k in range(T - 2):
        D[k, k:k + 3] = (1.0, -2.0, 1.0)
    bound = -G / fps ** 2 - D @ z
    result = minimize(lambda u: u @ u, np.zeros(T), jac=lambda u: 2 * u, method="SLSQP",
                      bounds=[(0.0, None)] * T, constraints=[{"type": "ineq", "fun": lambda u: D @ u - bound,
                                                              "jac": lambda u: D}],
                      options={"maxiter": 500, "ftol": 1e-12})
    if not result.success:
        raise RuntimeError(result.message)
    return result.x


def main(cases) -> None:
    for case in cases:
        motion = build_case(case).motion
        noisy, clean, _ = start_check._fits(motion)
        up = np.asarray(motion.reference_ground[0], float)
        z_ref, ma_ref = start_check.com_path(clean.body, clean.q, up, motion.fps)
        q = noisy.q.copy()
        q[:, 0:3] = planted_root(noisy.body, q, up, motion.fps)
        z, ma = start_check.com_path(noisy.body, q, up, motion.fps)
        u = least_lift(z, motion.fps)
        lifted = z + u
        ma_l = noisy.body.total_mass * (lifted[2:] - 2 * lifted[1:-1] + lifted[:-2]) * motion.fps ** 2
        print(f"{case} ({motion.n_frames} frames at {motion.fps:g} Hz)")
        print(start_check.com_line("planted start", z, ma, z_ref, ma_ref))
        print(start_check.com_line("lifted start ", lifted, ma_l, z_ref, ma_ref))
        print(f"  lifted > 1 cm in {(u > 0.01).sum()} frames, largest lift {1000 * u.max():.0f} mm", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or CASES)
