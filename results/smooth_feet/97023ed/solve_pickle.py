"""The corpus evaluation's smoother of the committed run results/smooth/6b87578-60hz on one
whole corpus case (SmoothOptions(rate_hz=60, threads=1, polish=None): b4c5f8f made the exact
polish the default after that run), its scores, the result pickled to OUT/<case>.pkl for
foot_split.py / results/smooth_feet/a01c0d8/foot_causes/timeline.py.
usage: python results/smooth_feet/97023ed/solve_pickle.py CORPUS OUT CASE
"""
import pickle
import sys
import time
from pathlib import Path

from problems.mocap.motion_file import read_motion
from problems.smooth import metrics
from problems.smooth.smoother import SmoothOptions, smooth_motion

KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct")


def main(corpus: Path, out: Path, case: str) -> None:
    motion = read_motion(corpus / f"{case}.h5")
    start, cpu = time.time(), time.process_time()
    result = smooth_motion(motion, SmoothOptions(rate_hz=60.0, threads=1, polish=None))
    s = metrics.score(metrics.output_of_result(result, motion), motion, motion.root_relative)
    print(f"{case}: " + ", ".join(f"{k} {s[k]:.3f}" for k in KEYS if k in s)
          + f" | {[(st.rate_hz, st.iterations, st.solver_status) for st in result.stages]}"
          + f" wall {time.time() - start:.0f} s cpu {time.process_time() - cpu:.0f} s", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"{case}.pkl", "wb") as f:
        pickle.dump(result, f)


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3])
