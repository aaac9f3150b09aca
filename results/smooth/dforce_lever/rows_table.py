"""Markdown rows of smoother rows (no solve): python results/smooth/dforce_lever/rows_table.py ROW.json ...

Each ROW.json a row of ``results/smooth/grf_lever/grf_lever.py --row`` or a corpus run's
``clips/CASE.json`` (its smoother row is taken). Prints one line per file: case, file name, GRF r
left / right, stance peak error % left / right (OpenSim cases; '-' elsewhere), MPJPE mm, acceleration
error mm/frame^2, sole skate / penetration / float mm, ground angle deg, ground offset mm, gravity
angle deg, root force % BW, the last stage's iterations (when the row has them).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def row_of(path: Path) -> dict:
    """The smoother row of ``path`` (module docstring)."""
    data = json.loads(path.read_text())
    if "rows" in data:
        return next(r for r in data["rows"] if r["method"] == "smoother")
    return data


def line(path: Path) -> str:
    """One markdown row (module docstring)."""
    r = row_of(path)
    pair = lambda a, b, f: f"{r[a]:{f}} / {r[b]:{f}}" if a in r else "-"  # noqa: E731
    its = r["stages"][-1][2] if "stages" in r else r.get("iterations", "-")
    return (f"| {r['clip']} | {path.name} | {pair('grf_corr_left', 'grf_corr_right', '.3f')} | "
            f"{pair('grf_peak_err_left_pct', 'grf_peak_err_right_pct', '.1f')} | {r['mpjpe_mm']:.2f} | {r['accel_mm']:.2f} | "
            f"{r['skate_sole_mm']:.2f} / {r['penetration_sole_mm']:.2f} / {r['float_sole_mm']:.2f} | "
            f"{r['ground_angle_deg']:.3f} | {r['ground_offset_mm']:.1f} | {r['gravity_angle_deg']:.3f} | "
            f"{r['root_force_pct']:.3f} | {its:g} |")


def main(argv: list[str]) -> int:
    """Print the table (module docstring)."""
    if not argv:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    print(f"# python results/smooth/dforce_lever/rows_table.py {' '.join(argv)} (no solve)")
    print("| case | row | GRF r L / R | peak % L / R | MPJPE mm | accel | skate / pen. / float mm | ground deg | "
          "offset mm | gravity deg | root F % BW | its |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for p in argv:
        print(line(Path(p)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
