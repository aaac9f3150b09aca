"""Whether one corpus case of two runs is the same solve (no solve): ``python results/smooth/same_case.py A B CASE``.

A and B are corpus run directories (``<run>/clips/CASE.json``, ``<run>/arrays/CASE-*.npz``; the output
of ``python -m problems.smooth.evaluation --out DIR``). Prints every field of the clip record and of
every method's row that differs (the code revision, wall and CPU times are expected to), then for every
per-frame array file of the case in A whether B's is identical (NaN equal to NaN). Exit 0 when every
metric, stage status, iteration count, objective and array is identical, 1 otherwise.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

EXPECTED = {"code", "time_s", "cpu_s", "wall_time_s"}
"""Fields allowed to differ between two runs of the same solve."""


def differences(a, b, where: str = "") -> list[str]:
    """Paths (``where``-prefixed) of the leaves of two JSON values that differ, with both values."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{where}.{k}: only in one" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += differences(a[k], b[k], f"{where}.{k}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b or (a != a and b != b) else [f"{where}: {a!r} -> {b!r}"]


def main(a: Path, b: Path, case: str) -> int:
    """Print the comparison (module docstring)."""
    print(f"# python results/smooth/same_case.py {a} {b} {case}")
    rec_a, rec_b = (json.loads((d / "clips" / f"{case}.json").read_text()) for d in (a, b))
    rows = lambda rec: {r["method"]: r for r in rec.pop("rows")}  # noqa: E731
    rows_a, rows_b = rows(rec_a), rows(rec_b)
    diffs = differences(rec_a, rec_b, "record") + differences(rows_a, rows_b, "rows")
    unexpected = [d for d in diffs if d.split(":")[0].rsplit(".", 1)[-1].split("[")[0] not in EXPECTED]
    for d in diffs:
        print(("EXPECTED  " if d not in unexpected else "DIFFERENT ") + d)
    same_arrays = True
    for path in sorted((a / "arrays").glob(f"{case}-*.npz")):
        x, y = np.load(path), np.load(b / "arrays" / path.name)
        same = x.files == y.files and all(np.array_equal(x[k], y[k], equal_nan=x[k].dtype.kind in "fc")
                                          for k in x.files)
        same_arrays &= same
        print(f"{path.name}: {len(x.files)} arrays, {'identical' if same else 'DIFFERENT'}")
    same = not unexpected and same_arrays
    print(f"{case}: {'the same solve' if same else 'NOT the same'} ({len(unexpected)} unexpected field differences; "
          f"metrics compared: {sum(len(r) for r in rows_a.values())} row fields)")
    return 0 if same else 1


if __name__ == "__main__":
    if len(sys.argv) != 4:
        print(__doc__.splitlines()[0], file=sys.stderr)
        sys.exit(2)
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]))
