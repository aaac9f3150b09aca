"""The session's decision rule on two corpus runs (no solve): item-5 targets old -> new.

usage: python results/smooth/targets_diff.py OLD NEW
OLD: a run directory or REV:results/smooth/<run> (read with git show); NEW: a run directory. Each run's
``summary.json`` ``targets``. Prints every target's value text and pass, old -> new, the counts met, the
targets met by OLD and not by NEW (lost) and the verdict: KEEP when NEW meets at least as many as OLD and
loses none, else REVERT.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def targets(run: str) -> dict[str, dict]:
    """id -> target of the run's summary.json (module docstring)."""
    if ":" in run:
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{run}/summary.json"], capture_output=True, text=True,
                              check=True).stdout
    else:
        text = (Path(run) / "summary.json").read_text()
    return {t["id"]: t for t in json.loads(text)["targets"]["targets"]}


def main(old: str, new: str) -> int:
    """Print the lines (module docstring)."""
    a, b = targets(old), targets(new)
    print(f"# python results/smooth/targets_diff.py {old} {new} (no solve)")
    for k in a:
        mark = lambda t: "PASS" if t["pass"] else "FAIL"  # noqa: E731
        print(f"{k:28s} {a[k]['value_text']:>16s} {mark(a[k])} -> {b[k]['value_text']:>16s} {mark(b[k])}")
    met_a = {k for k in a if a[k]["pass"]}
    met_b = {k for k in b if b[k]["pass"]}
    lost = sorted(met_a - met_b)
    print(f"met {len(met_a)} -> {len(met_b)} of {len(b)}; newly met: {', '.join(sorted(met_b - met_a)) or 'none'}; "
          f"lost: {', '.join(lost) or 'none'}")
    print("verdict: " + ("KEEP" if len(met_b) >= len(met_a) and not lost else "REVERT"))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__.splitlines()[2], file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
