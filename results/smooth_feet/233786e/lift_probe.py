"""The ballistic lift of flight_case.py on the four pelvis-relative corpus cases at several cut-offs
(no solve): per case and cut-off the flights (take-off frame, landing frame, take-off speed m/s,
largest lift mm), the lift's RMS error against the clean clip's (mm; no lift beside it) and the
planted height's most negative second difference (m/s^2: below -9.81 the ground would have to pull).
usage: python results/smooth_feet/233786e/lift_probe.py [CUTOFF ...]   (default 3 4 6 8)
"""
import sys
from pathlib import Path

import numpy as np
from scipy.signal import butter, filtfilt

sys.path.insert(0, str(Path(__file__).resolve().parent))
import flight_case  # noqa: E402  (the same lift as the measured solves)

from problems.smooth import case_solve  # noqa: E402

CASES = ("deepmimic_jump-relative", "deepmimic_run-relative", "deepmimic_walk-relative",
         "opensim_gait2354_walk-relative")


def main(cutoffs: list[float]) -> None:
    for case in CASES:
        m = case_solve.build_case(case).motion
        true = flight_case.clean_lift(m)
        raw = flight_case.planted_height(np.asarray(m.positions, float), list(m.names), np.asarray(m.up, float))
        print(f"{case} ({m.n_frames} frames at {m.fps:g} Hz): no lift RMS {1000 * np.sqrt(np.mean(true ** 2)):.1f} mm, "
              f"clean lift largest {1000 * true.max():.0f} mm")
        for hz in cutoffs:
            b, a = butter(2, hz / (m.fps / 2))
            c = filtfilt(b, a, raw)
            u, flights = flight_case.lift(m, hz)
            err = 1000 * np.sqrt(np.mean((u - true) ** 2))
            print(f"  {hz:g} Hz: lift RMS error {err:6.1f} mm, largest {1000 * u.max():4.0f} mm, min c'' "
                  f"{(np.diff(c, 2) * m.fps ** 2).min():6.1f} m/s^2; flights "
                  + ", ".join(f"({s}, {e}, {v:.2f}, {h:.0f})" for s, e, v, h in flights))


if __name__ == "__main__":
    main([float(x) for x in sys.argv[1:]] or [3.0, 4.0, 6.0, 8.0])
