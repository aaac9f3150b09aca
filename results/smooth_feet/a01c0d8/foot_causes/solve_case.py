"""The corpus evaluation's smoother on whole corpus cases (SmoothOptions(rate_hz=60, threads=1),
as python -m problems.smooth.evaluation --rate 60 --threads 1 runs it), scores and the skate
split by load (problems.smooth.foot_compare.result_skate_by_phase); each result pickled to OUT.
With a 4th argument ``slowgate``: the support gate of gate_variant.py (beside this file) instead.
usage: python results/smooth_feet/a01c0d8/foot_causes/solve_case.py CORPUS OUT CASE[,CASE...] [slowgate]"""
import pickle
import sys
import time
from pathlib import Path

from problems.mocap.motion_file import read_motion
from problems.smooth import foot_compare, metrics
from problems.smooth.smoother import SmoothOptions, smooth_motion

KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct")
corpus, out = Path(sys.argv[1]), Path(sys.argv[2])
if sys.argv[4:] == ["slowgate"]:
    sys.path.insert(0, str(Path(__file__).parent))
    import gate_variant  # noqa: F401  (replaces problems.smooth.energy.gated_support_term)
out.mkdir(parents=True, exist_ok=True)
for case in sys.argv[3].split(","):
    motion = read_motion(corpus / f"{case}.h5")
    start, cpu = time.time(), time.process_time()
    result = smooth_motion(motion, SmoothOptions(rate_hz=60.0, threads=1))
    s = metrics.score(metrics.output_of_result(result, motion), motion, motion.root_relative)
    print(f"{case}: " + ", ".join(f"{k} {s[k]:.3f}" for k in KEYS if k in s)
          + f" | {[(st.rate_hz, st.iterations, st.solver_status) for st in result.stages]}"
          + f" wall {time.time() - start:.0f} s cpu {time.process_time() - cpu:.0f} s", flush=True)
    split = foot_compare.result_skate_by_phase(result, motion)
    if split is not None:
        print(foot_compare.phase_line(split), flush=True)
    with open(out / f"{case}.pkl", "wb") as f:
        pickle.dump(result, f)
