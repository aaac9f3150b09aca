"""What dominates the projected full KW table, and the ladder stage's source order as a
schedule lever, read from the committed table alone (issue 16 item 3):
``python -m bench.gaits_failures_order [--table CSV] [--first-pass REV] [--out MD]``.

The projection is ``bench.gaits_failures_rules``': the first pass (the rows' whole-search
``seconds`` at ``--first-pass``, before any ladder) plus every ladder the committed rows'
evidence records, each ladder's IPOPT seconds replayed under the stage's rules as the code
runs now (``gaits_failures_rules.stage_rules_final``), on 2 workers perfectly packed; no
overhead outside the solves is added here (it is in gaits_failures_rules' table), so the
minutes are lower bounds. The split says which seconds went to points that ended solved
(the attempt that solved them, and the failed attempts before) and which to points still
unsolved: the last is the failures' cost that no schedule can avoid without losing
evidence; the first is the cost of an oracle schedule, which knows each point's winning
attempt. Last, both schedule levers together: a cut first-pass budget (``table_time``'s
projection) and the source order.

The lever replayed is the order in which a failed row's ladder sources are taken: the
ladders of each row (one per source, its note ``ladder retry stage from (P)``) keep their
committed outcomes and seconds, are re-ordered by the direction of their source (``ORDER``:
speed, then step length, then both, then any that changes the slope, committed order within
a kind), and a row that a ladder solved stops at it. This assumes a ladder's outcome does
not depend on when it runs (its source's stored optimum is the same); a source the stage
itself solved later in the run may not have existed at the earlier position: the replay is
an estimate of the lever, not a measurement of a run. The per-kind success rates come from
the same ladders (in sample).
"""

from __future__ import annotations

import argparse
import csv
import re
import sys
from collections.abc import Sequence
from pathlib import Path

from problems.common.atomic import atomic_path
from problems.gaits.table_time import projection
from bench.gaits_failures_rules import FIRST_PASS_REV, ROOT, TABLE, first_pass_rows, ladders, stage_rules_final

OUT = ROOT / "results" / "bench" / "gaits_failures_order.md"
AXES = ("speed", "step", "slope")
ORDER = ("speed", "step", "speed+step", "slope", "speed+slope", "step+slope", "speed+step+slope")
"""Source directions, the order the lever takes them in: ``table_ladder --order direction``
(``table_ladder_pick.DIRECTIONS``, then the slope-changing ones by distance)."""
_SOURCE = re.compile(r"ladder retry stage from \(([-+0-9.e]+), ([-+0-9.e]+), ([-+0-9.e]+)\)")
Point = tuple[float, float, float]


def _key(r: dict) -> Point:
    return float(r["speed_kmh"]), float(r["step_length_m"]), float(r["slope_deg"])


def direction(row: Point, source: Point) -> str:
    """Which axes a ladder from ``source`` to ``row`` changes ('speed', 'step+slope', ...)."""
    return "+".join(a for a, x, y in zip(AXES, row, source) if abs(x - y) > 1e-9) or "none"


def attempts(r: dict) -> list[tuple[str, float, bool]]:
    """A row's ladder attempts in committed order (earliest first): (source direction, IPOPT
    seconds under the stage's current rules, whether it solved the row)."""
    chunks = r.get("evidence", "").split(" || ")
    found = []
    for k in range(1, len(chunks)):
        match = _SOURCE.search(chunks[k])
        if not match:
            continue
        group = ladders([{**r, "evidence": chunks[k - 1]}])
        if not group:
            continue
        seconds = sum(stage_rules_final(lad)[0] for lad in group)
        won = k == 1 and r["status"] == "solved" and any(lad.end == "solved" for lad in group)
        found.append((direction(_key(r), tuple(float(v) for v in match.groups())), seconds, won))
    return found[::-1]


def reordered(tries: Sequence[tuple[str, float, bool]]) -> float:
    """Seconds of a row's ladders taken in ``ORDER`` (stable), stopping at the one that solved it."""
    total = 0.0
    for kind, seconds, won in sorted(tries, key=lambda t: ORDER.index(t[0]) if t[0] in ORDER else len(ORDER)):
        total += seconds
        if won:
            break
    return total


def _min(seconds: float) -> str:
    return f"{seconds / 2 / 60:.1f}"


def report(rows: Sequence[dict], first: Sequence[dict], source: str, rev: str) -> str:
    """The markdown report: the split of the projection and the source-order lever."""
    now = {_key(r): r for r in rows}
    fp = {"solved there": 0.0, "failed there, solved later": 0.0, "failed there, still unsolved": 0.0}
    for r in first:
        later = now.get(_key(r), {}).get("status") == "solved"
        fp["solved there" if r["status"] == "solved" else
           "failed there, solved later" if later else "failed there, still unsolved"] += float(r["seconds"])
    tries = {_key(r): attempts(r) for r in rows}
    lad = {"the ladder that solved the row": 0.0, "failed ladders of rows solved later": 0.0,
           "ladders of rows still unsolved": 0.0}
    for point, group in tries.items():
        for _, seconds, won in group:
            unsolved = now[point]["status"] != "solved"
            lad["ladders of rows still unsolved" if unsolved else "the ladder that solved the row" if won else
                "failed ladders of rows solved later"] += seconds
    total = sum(fp.values()) + sum(lad.values())
    lines = ["# What dominates the projected full KW table; the ladder sources' order (issue 16 item 3)", "",
             f"`python -m bench.gaits_failures_order --table {source} --first-pass {rev}` (see its docstring). Minutes "
             "on 2 workers perfectly packed, seconds under the committed runs' load (2 cores shared by 8 engineers); IPOPT "
             "seconds only (lower bounds).", "",
             "| stage | seconds went to | s | min on 2 workers | share % |", "|---|---|---|---|---|"]
    for stage, split in (("first pass", fp), ("ladder stage", lad)):
        for what, seconds in split.items():
            lines.append(f"| {stage} | {what} | {seconds:.0f} | {_min(seconds)} | {100 * seconds / total:.0f} |")
    oracle = fp["solved there"] + lad["the ladder that solved the row"]
    lines += [f"| both | total | {total:.0f} | {_min(total)} | 100 |", "",
              f"An oracle schedule (only each solved row's winning attempt: {oracle:.0f} s) needs {_min(oracle)} min on "
              f"2 workers at these solve costs; the 20-min target needs the solves themselves "
              f"{oracle / 2 / 60 / 20:.1f} x cheaper even then. Failed attempts: "
              f"{100 * (total - oracle) / total:.0f} % of the projection.", ""]
    kinds: dict[str, list[int | float]] = {}
    for group in tries.values():
        for kind, seconds, won in group:
            k = kinds.setdefault(kind, [0, 0, 0.0, 0.0])
            k[0] += 1
            k[1] += won
            k[2 if won else 3] += seconds
    lines += ["Ladders by the direction of their source (all committed attempts):", "",
              "| source direction | ladders | solved | solved ladders' s | failed ladders' s | s per solved row |",
              "|---|---|---|---|---|---|"]
    for kind in sorted(kinds, key=lambda k: ORDER.index(k) if k in ORDER else len(ORDER)):
        n, won, ok_s, bad_s = kinds[kind]
        per = f"{(ok_s + bad_s) / won:.0f}" if won else "-"
        lines.append(f"| {kind} | {n} | {won} | {ok_s:.0f} | {bad_s:.0f} | {per} |")
    committed = sum(s for group in tries.values() for _, s, _ in group)
    lever = sum(reordered(group) for group in tries.values())
    solved = sum(any(w for *_, w in group) for group in tries.values())
    lines += ["", f"Lever: sources taken in the order {', '.join(ORDER[:4])}, then the rest (the row stops at the ladder "
              f"that solved it; {solved} rows solved by a ladder, all kept by construction): ladder stage "
              f"{committed:.0f} -> {lever:.0f} s ({_min(committed)} -> {_min(lever)} min on 2 workers, "
              f"{100 * (committed - lever) / committed if committed else 0:.0f} % less); full table "
              f"{_min(total)} -> {_min(total - committed + lever)} min (target 20)."]
    won = sorted(s for group in tries.values() for _, s, w in group if w)
    median = won[len(won) // 2] if won else 0.0
    lines += ["", "Both schedule levers together: the first pass with budget B (``problems.gaits.table_time.projection``: a "
              "solved point that took longer is lost to the first pass, a failed one takes at most the cut budget's "
              "share), each lost point solved by one ladder at the winning ladders' median "
              f"({median:.1f} s; an estimate), the ladders in direction order:", "",
              "| first-pass budget (s) | first pass s | points lost to it | their ladders s (est.) | ladder stage s | "
              "full table (min on 2 workers) | target (min) |", "|---|---|---|---|---|---|---|"]
    for budget in (30.0, 60.0, 120.0):
        lost, first_s = projection(first, budget)
        lines.append(f"| {budget:g} | {first_s:.0f} | {lost} | {lost * median:.0f} | {lever:.0f} | "
                     f"{_min(first_s + lost * median + lever)} | 20 |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_failures_order", description=__doc__.split("\n\n")[0])
    p.add_argument("--table", type=Path, default=TABLE, help="gait table CSV (default: the committed KW table)")
    p.add_argument("--out", type=Path, default=OUT, help="markdown report to write")
    p.add_argument("--first-pass", default=FIRST_PASS_REV, help=f"commit of the first-pass table (default {FIRST_PASS_REV})")
    args = p.parse_args(argv)
    if not args.table.is_file():
        print(f"error: {args.table} does not exist", file=sys.stderr)
        return 2
    first = first_pass_rows(args.first_pass)
    if first is None:
        print(f"error: --first-pass {args.first_pass}: no results/gaits/kneed/table.csv at that commit", file=sys.stderr)
        return 2
    with open(args.table, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    try:
        source = args.table.resolve().relative_to(ROOT)
    except ValueError:
        source = args.table
    text = report(rows, first, str(source), args.first_pass)
    with atomic_path(args.out) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
