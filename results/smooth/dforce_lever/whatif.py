"""What-if of the item-5 targets: a corpus run's rows with some cases' smoother rows replaced (no solve).

usage: python results/smooth/dforce_lever/whatif.py RUN ROW.json [ROW.json ...]
RUN: a corpus run directory (``clips/CASE.json``, ``summary.json``); each ROW.json a smoother row
written by ``results/smooth/grf_lever/grf_lever.py --row`` (its ``clip`` names the case it replaces).
Judges :func:`problems.smooth.targets.evaluate_targets` on the run's rows (the baselines and the
reference rows as the run has them) with those smoother rows in place of the run's, and prints, as
``targets_diff.py`` does, every target old (the run's ``summary.json``) -> what-if, the counts met,
the targets lost, both runs' failed solves (smoother status not "solved": the run's own rows are
judged with them, as :func:`problems.smooth.targets.evaluate_targets` does), each replaced row's
status and stages, and the verdict of the session's rule (KEEP: at least as many met, none lost);
NOT JUDGED when a replaced row is unsolved where the run's own row of the case was solved. A
missing or unreadable file: one-line error, exit 2.
The cases not replaced keep the run's rows: a lever that acts on every track (a default) can move
them too, so this is the lever's effect on the replaced cases only, not a corpus run.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from problems.smooth.baselines import BASELINES  # noqa: E402
from problems.smooth.targets import SMOOTHER, evaluate_targets  # noqa: E402


def whatif(run: Path, replaced: list[dict]) -> tuple[dict, dict, dict[str, str]]:
    """(the run's summary targets, the what-if targets, the run's own smoother status of each
    replaced case) (module docstring)."""
    by_clip = {r["clip"]: r for r in replaced}
    rows: list[dict] = []
    clips = []
    before: dict[str, str] = {}
    for path in sorted((run / "clips").glob("*.json")):
        record = json.loads(path.read_text())
        clips.append(record["clip"])
        for row in record["rows"]:
            if row["method"] == SMOOTHER and record["clip"] in by_clip:
                before[record["clip"]] = row["status"]
                row = {k: v for k, v in by_clip.pop(record["clip"]).items() if k != "stages"}
            rows.append(row)
    if by_clip:
        raise ValueError(f"no case {', '.join(by_clip)} in {run}/clips")
    baselines = [m for m in BASELINES if any(r["method"] == m for r in rows)]
    new = evaluate_targets(rows, baselines, clips)
    old = json.loads((run / "summary.json").read_text())["targets"]
    return old, new, before


def main(argv: list[str]) -> int:
    """Print the lines (module docstring)."""
    if len(argv) < 2 or not (Path(argv[0]) / "summary.json").is_file():
        print(__doc__.splitlines()[2], file=sys.stderr)
        return 2
    try:
        replaced = [json.loads(Path(p).read_text()) for p in argv[1:]]
        old, new, before = whatif(Path(argv[0]), replaced)
    except (OSError, ValueError, KeyError) as error:     # JSONDecodeError is a ValueError
        print(f"error: {str(error).splitlines()[0]}", file=sys.stderr)
        return 2
    a = {t["id"]: t for t in old["targets"]}
    b = {t["id"]: t for t in new["targets"]}
    print(f"# python results/smooth/dforce_lever/whatif.py {' '.join(argv)} (no solve)")
    mark = lambda t: "PASS" if t["pass"] else "FAIL"  # noqa: E731
    for k in a:
        worst = [c for c, v in b[k]["per_clip"].items() if v == b[k]["value"]]
        print(f"{k:28s} {a[k]['value_text']:>16s} {mark(a[k])} -> {b[k]['value_text']:>16s} {mark(b[k])}"
              f"  ({', '.join(worst) or '-'})")
    met_a = {k for k in a if a[k]["pass"]}
    met_b = {k for k in b if b[k]["pass"]}
    lost = sorted(met_a - met_b)
    print(f"met {len(met_a)} -> {len(met_b)} of {len(b)}; newly met: {', '.join(sorted(met_b - met_a)) or 'none'}; "
          f"lost: {', '.join(lost) or 'none'}")
    print(f"failed solves (smoother status not 'solved'): run {', '.join(old['failed_solves']) or 'none'}; "
          f"what-if {', '.join(new['failed_solves']) or 'none'}")
    for r in replaced:
        print(f"replaced {r['clip']}: status {r['status']} (the run's row: {before[r['clip']]}); stages "
              + ", ".join(f"{rate:g} Hz {status} {its} its" for rate, status, its in r.get("stages", [])))
    worse = [r["clip"] for r in replaced if r["status"] != "solved" and before[r["clip"]] == "solved"]
    if worse:
        print(f"verdict on these cases: NOT JUDGED (replaced rows unsolved where the run's were solved: {', '.join(worse)})")
    else:
        print("verdict on these cases: " + ("KEEP" if len(met_b) >= len(met_a) and not lost else "REVERT"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
