"""Whether a corpus run's world-frame rows are the gravity-tie option's whole-case solves (no solve).

usage: python results/smooth/gravity_tie/agree.py RUN
RUN: a corpus run directory (``results/smooth/<run>/clips/CASE.json``). For each ``tie_CASE_sigma1e-4.txt``
beside this script (``gravity_tie.py`` at e826a78: the tie added by wrapping ``build_energy``), every metric
of its table's ``tie`` column (3 decimals) against the run's smoother row printed the same way, and the
count of metrics equal to the digit shown. The run's code holds the tie as its default
(``Weights.sigma_g_tie_world``, 822e4d7), so the two differ only in how the term enters the CasADi graph.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def tie_table(path: Path) -> dict[str, str]:
    """metric -> the ``tie`` column's text of a ``tie_CASE_sigma1e-4.txt``."""
    rows, inside = {}, False
    for line in path.read_text().splitlines():
        parts = line.split()
        if parts[:3] == ["metric", "default", "tie"]:
            inside = True
        elif inside and len(parts) == 3:
            rows[parts[0]] = parts[2]
        elif inside:
            break
    return rows


def shown(value, like: str) -> str:
    """``value`` printed as ``like`` is (its decimals; 'n/a' for a missing number)."""
    if not isinstance(value, (int, float)) or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a" if like == "n/a" else str(value)
    digits = len(like.split(".")[1]) if "." in like else 0
    return f"{value:.{digits}f}"


def main(run: Path) -> int:
    """Print the lines (module docstring)."""
    print(f"# python results/smooth/gravity_tie/agree.py {run} (no solve)")
    for path in sorted(HERE.glob("tie_*_sigma1e-4.txt")):
        case = path.name[len("tie_"):-len("_sigma1e-4.txt")]
        rec = run / "clips" / f"{case}.json"
        if not rec.is_file():
            print(f"{case}: not in {run}")
            continue
        row = next(r for r in json.loads(rec.read_text())["rows"] if r["method"] == "smoother")
        table = tie_table(path)
        cells = [(k, v, shown(row.get(k), v)) for k, v in table.items()]
        same = sum(a == b for _, a, b in cells)
        print(f"{case}: {same} of {len(cells)} equal to the digit shown; " + ", ".join(
            f"{k} {a} -> {b}" + ("" if a == b else " (differs)") for k, a, b in cells))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__.splitlines()[2], file=sys.stderr)
        sys.exit(2)
    sys.exit(main(Path(sys.argv[1])))
