"""The smoother row of every corpus case: the corpus run before the noisy-foot rule
(results/smooth/ac91d24-60hz, read with git show 7805ae6:...; world-frame records of a01c0d8's
code, the same numbers at ac91d24) against a run at a later code (RUN_DIR, e.g. the committed
results/smooth/<code>-60hz). No solve.
usage: python results/smooth_feet/a23bf18/compare_runs.py RUN_DIR"""
import json
import subprocess
import sys
from pathlib import Path

KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct")
ROOT = Path(__file__).resolve().parents[3]


def smoother_row(record: dict) -> dict:
    return next(r for r in record["rows"] if r["method"] == "smoother")


def main(run_dir: Path) -> None:
    print(f"# python results/smooth_feet/a23bf18/compare_runs.py {run_dir}: smoother rows, before (ac91d24-60hz) -> after")
    for f in sorted((run_dir / "clips").glob("*.json")):
        old = json.loads(subprocess.run(["git", "-C", str(ROOT), "show", f"7805ae6:results/smooth/ac91d24-60hz/clips/{f.name}"],
                                        capture_output=True, text=True, check=True).stdout)
        new = json.loads(f.read_text())
        a, b = smoother_row(old), smoother_row(new)
        print(f"{f.stem} (code {old['code']} -> {new['code']}): " + ", ".join(
            f"{k.replace('_mm', '').replace('_sole', '')} {a[k]:.2f} -> {b[k]:.2f}" for k in KEYS
            if a.get(k) is not None and b.get(k) is not None) + f" [{b['status']}]")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
