"""Issue 12 item 5's targets of a committed corpus run with some cases' smoother rows replaced by
a lever's whole-case results (no solve): what a corpus run with that option would score, where
the replaced cases are the only ones the option changes.

Each LEVER file is the output of ``results/smooth_feet/53f68c3/lever_case.py`` (via lever_job.sh):
per case a head line ``CASE (N frames at ...`` and ``metric default variant`` lines; the variant
column (3 decimals) replaces that metric of the run's smoother row of CASE
(RUN/clips/CASE.json). Targets by ``problems.smooth.targets.evaluate_targets`` with the run's
baselines, printed as run -> with the lever, and the worst case of each.

usage: python results/smooth_feet/e826a78/whatif_targets.py RUN LEVER [LEVER ...]
"""
import copy
import json
import re
import sys
from pathlib import Path

from problems.smooth.baselines import BASELINES
from problems.smooth.targets import SMOOTHER, evaluate_targets

HEAD = re.compile(r"^(\S+) \(\d+ frames at ")
METRIC = re.compile(r"^(\w+)\s+(\S+)\s+(-?[0-9.]+|nan)$")


def lever_rows(path: Path) -> dict[str, dict[str, float]]:
    """case -> {metric: variant value} of one lever output."""
    out: dict[str, dict[str, float]] = {}
    case = None
    for line in path.read_text().splitlines():
        head = HEAD.match(line)
        if head:
            case = head.group(1)
            out[case] = {}
            continue
        m = METRIC.match(line)
        if case is not None and m and m.group(1) not in ("metric", "iterations", "status"):
            out[case][m.group(1)] = float(m.group(3))
    return out


def run_rows(run: Path) -> list[dict]:
    rows: list[dict] = []
    for f in sorted((run / "clips").glob("*.json")):
        rows += json.loads(f.read_text())["rows"]
    return rows


def summary(targets: dict) -> dict[str, tuple]:
    return {t["id"]: (t["value"], t["pass"], worst(t)) for t in targets["targets"]}


def worst(t: dict) -> str:
    per = {c: v for c, v in (t.get("per_clip") or {}).items() if v is not None}
    if not per:
        return ""
    pick = min if t["id"].startswith(("mpjpe", "grf_corr")) else max
    c = pick(per, key=per.get)
    return f"{c} {per[c]:.3g}"


def main() -> None:
    run = Path(sys.argv[1])
    rows = run_rows(run)
    levers: dict[str, dict[str, float]] = {}
    for p in sys.argv[2:]:
        levers.update(lever_rows(Path(p)))
    new = copy.deepcopy(rows)
    for r in new:
        if r["method"] == SMOOTHER and r["clip"] in levers:
            r.update(levers[r["clip"]])
    baselines = [m for m in BASELINES if any(r["method"] == m for r in rows)]
    before, after = summary(evaluate_targets(rows, baselines)), summary(evaluate_targets(new, baselines))
    print(f"# {run} with the smoother rows of {', '.join(sorted(levers))} from {', '.join(sys.argv[2:])}")
    print(f"met: {sum(v[1] for v in before.values())} -> {sum(v[1] for v in after.values())} of {len(before)}")
    for k in before:
        (v0, p0, w0), (v1, p1, w1) = before[k], after[k]
        print(f"{k:30s} {v0:9.3f} {'PASS' if p0 else 'FAIL'} ({w0}) -> {v1:9.3f} {'PASS' if p1 else 'FAIL'} ({w1})")


if __name__ == "__main__":
    main()
