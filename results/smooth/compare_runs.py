"""The smoother row of every corpus case of two corpus runs, old -> new (no solve).

usage: python results/smooth/compare_runs.py OLD NEW
OLD: a git revision and run directory, REV:results/smooth/<run> (read with git show, for a run
removed from the tree), or a run directory; NEW: a run directory (``<run>/clips/*.json``).
Prints one line per case of NEW: each metric of the smoother row, old -> new, and both
records' code and status.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

KEYS = ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm", "float_sole_mm", "ground_angle_deg",
        "ground_offset_mm", "gravity_angle_deg", "root_force_pct", "grf_corr_left", "grf_corr_right",
        "grf_peak_err_left_pct", "grf_peak_err_right_pct", "iterations", "time_s", "cpu_s")
ROOT = Path(__file__).resolve().parents[2]


def record(old: str, name: str) -> dict:
    """The clip record ``name`` (file name) of the run ``old`` (module docstring)."""
    if ":" in old:
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{old}/clips/{name}"],
                              capture_output=True, text=True, check=True).stdout
    else:
        text = (Path(old) / "clips" / name).read_text()
    return json.loads(text)


def smoother_row(rec: dict) -> dict:
    """The smoother's row of a clip record."""
    return next(r for r in rec["rows"] if r["method"] == "smoother")


def main(old: str, new: Path) -> int:
    """Print the lines (module docstring)."""
    print(f"# python results/smooth/compare_runs.py {old} {new}: smoother rows, old -> new")
    for f in sorted((new / "clips").glob("*.json")):
        a_rec, b_rec = record(old, f.name), json.loads(f.read_text())
        a, b = smoother_row(a_rec), smoother_row(b_rec)
        print(f"{f.stem} (code {a_rec['code']} -> {b_rec['code']}, {a['status']} -> {b['status']}): " + ", ".join(
            f"{k.replace('_mm', '').replace('_sole', '')} {a[k]:.2f} -> {b[k]:.2f}" for k in KEYS
            if isinstance(a.get(k), (int, float)) and isinstance(b.get(k), (int, float))))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__.splitlines()[2], file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], Path(sys.argv[2])))
