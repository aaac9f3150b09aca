"""Where a gait table's time goes, from its own journal (issue 16 item 3: the full KW table
in <= 20 min on 2 cores): ``python -m problems.gaits.table_time DIR [DIR ...] --out FILE.md``.

Reads each ``DIR/table.csv`` (the worker's whole-search wall time per point in ``seconds``,
the knee sequences tried and what each gave in ``candidates``/``evidence``, the start in
``warm_from``/``evidence``) and writes, per table, the per-point split: solved vs failed,
by the sequence that won (strike-release first try, or bent-contact after strike-release
failed), by how a failed point's first sequence ended (out of time, converged but judged
failed, other), and by start kind (the earlier table's optimum at the point, a solved grid
neighbour along the speed / step-length / slope axis, a farther solved point, cold). Then
a first-pass budget projection: with budget B (s) instead of the row's, a solved point that
took longer than B counts as lost on the first pass (conservative: the budget is a deadline
for each IPOPT solve, and a last solve may overrun it: df44c21 kept a 141-s bent-contact
gait under its 120-s budget), and a failed point that ran out of its budget
b takes ``seconds * B / b`` (a search that ran out uses its whole budget), any other failed
point ``min(seconds, 1.5 B + 60)`` (the hard limit); the table's point time on ``--workers``
is compared with the 20-min target. Wall times are the worker's under the load of the run
(2 cores shared by 8 engineers), not idle-machine times.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail
from problems.gaits.table_schedule import _BUDGET, _RAN_OUT, _START, hard_limit

BUDGETS = (30.0, 45.0, 60.0, 90.0, 120.0, 150.0)
"""First-pass budgets (s) projected; 120 s is the committed tables' (``FIRST_PASS_S``)."""

AXES = ("speed", "step length", "slope")


def start_kind(row: Mapping[str, str]) -> str:
    """How the point's search was started: 'earlier optimum' (``--warm-table``),
    'neighbour (AXIS)' (the axis along which the start differs), 'nearest (2+ steps)'
    (``--complete``), 'cold' or 'warm (other)'."""
    evidence = row.get("evidence", "").split("earlier attempt:")[0]
    if "earlier table's optimum" in evidence:
        return "earlier optimum"
    if "nearest solved point" in evidence:
        return "nearest (2+ steps)"
    if not row.get("warm_from", ""):
        return "cold"
    found = _START.search(evidence)
    if found is None:
        return "warm (other)"
    here = [float(row[k]) for k in ("speed_kmh", "step_length_m", "slope_deg")]
    differ = [AXES[a] for a, v in enumerate(float(g) for g in found.groups()) if abs(v - here[a]) > 1e-9]
    return f"neighbour ({', '.join(differ)})" if differ else "warm (other)"


def winner(row: Mapping[str, str]) -> str:
    """'strike-release' (solved by the first sequence), 'bent-contact after strike-release
    failed', or 'failed'."""
    if row.get("status") != "solved":
        return "failed"
    return row.get("knee_sequence", "") + ("" if "failed" not in row.get("candidates", "") else
                                          " after strike-release failed")


def first_sequence_end(row: Mapping[str, str]) -> str:
    """How a failed point's first sequence (strike-release) ended: 'out of time',
    'converged, judged failed', 'ended by the hard limit (no result)', 'crashed' (the
    search raised: status 'error: ...') or 'other'."""
    if row.get("status", "").startswith("error"):
        return "crashed"
    evidence = row.get("evidence", "")
    if "no candidate's result" in evidence.split("earlier attempt:")[0]:
        return "ended by the hard limit (no result)"
    first = evidence.split(" | ")[0].split("||")[0]
    if any(mark in first for mark in _RAN_OUT):
        return "out of time"
    if "IPOPT Solve_Succeeded" in first or "IPOPT Solved_To_Acceptable_Level" in first:
        return "converged, judged failed"
    return "other"


def ran_out_budget(row: Mapping[str, str]) -> float | None:
    """The budget (s) a failed row's search ran out of (its note, default 120 s), or None."""
    current = row.get("evidence", "").split("earlier attempt:")[0]
    if not any(mark in current for mark in _RAN_OUT):
        return None
    found = _BUDGET.search(current)
    return float(found.group(1)) if found else 120.0


def _stats(values: Sequence[float]) -> str:
    if not values:
        return "0 | - | - | -"
    return f"{len(values)} | {statistics.median(values):.1f} | {max(values):.1f} | {sum(values):.0f}"


def _group(rows: Iterable[Mapping[str, str]], key) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in rows:
        out.setdefault(key(r), []).append(float(r["seconds"]))
    return dict(sorted(out.items()))


def projection(rows: Sequence[Mapping[str, str]], budget: float) -> tuple[int, float]:
    """(solved points lost on the first pass, projected point time in s) with first-pass
    budget ``budget`` (module docstring)."""
    lost, total = 0, 0.0
    for r in rows:
        t = float(r["seconds"])
        if r.get("status") == "solved":
            if t > budget:
                lost += 1
                total += budget
            else:
                total += t
            continue
        b = ran_out_budget(r)
        total += t * budget / b if b else min(t, hard_limit(budget))
    return lost, total


def table_section(name: str, rows: Sequence[Mapping[str, str]], grid_size: int, workers: int,
                  target_s: float) -> list[str]:
    """The markdown lines of one table's split and projection."""
    solved = [float(r["seconds"]) for r in rows if r["status"] == "solved"]
    failed = [float(r["seconds"]) for r in rows if r["status"] != "solved"]
    total = sum(solved) + sum(failed)
    lines = [f"## {name}", "",
             f"{len(rows)} rows of {grid_size}: {len(solved)} solved, {len(failed)} failed; point time "
             f"{total:.0f} s, failures {100 * sum(failed) / total:.0f} % of it." if total else f"{len(rows)} rows.",
             "", "| group | points | median (s) | max (s) | sum (s) |", "|---|---|---|---|---|",
             f"| solved | {_stats(solved)} |", f"| failed | {_stats(failed)} |"]
    for title, key, subset in (("won by", winner, [r for r in rows if r["status"] == "solved"]),
                               ("failed, first sequence", first_sequence_end, [r for r in rows if r["status"] != "solved"]),
                               ("solved, start", start_kind, [r for r in rows if r["status"] == "solved"]),
                               ("failed, start", start_kind, [r for r in rows if r["status"] != "solved"])):
        lines += [f"| {title}: {k} | {_stats(v)} |" for k, v in _group(subset, key).items()]
    per_point = total / len(rows) if rows else 0.0
    lines += ["", f"20-min target: {grid_size} points on {workers} workers in {target_s:.0f} s allow "
                  f"{workers * target_s / grid_size:.1f} s per point; this table's rows took {per_point:.1f} s per "
                  f"point ({grid_size} x that / {workers} = {grid_size * per_point / workers / 60:.0f} min).", "",
              "| first-pass budget (s) | solved lost | projected point time (s) | / workers (min) |", "|---|---|---|---|"]
    for b in BUDGETS:
        lost, t = projection(rows, b)
        lines.append(f"| {b:g} | {lost} | {t:.0f} | {t / workers / 60:.1f} |")
    return lines + [""]


def read_rows(directory: Path) -> list[dict[str, str]]:
    """The rows of ``directory/table.csv``; ValueError when it is missing or has no ``seconds``."""
    path = directory / "table.csv"
    if not path.is_file():
        raise ValueError(f"{path} does not exist")
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if rows and "seconds" not in rows[0]:
        raise ValueError(f"{path} has no 'seconds' column")
    return rows


def parser() -> Parser:
    p = Parser(prog="python -m problems.gaits.table_time", description=__doc__.split("\n\n")[0])
    p.add_argument("tables", nargs="+", type=Path, help="table directories (each with table.csv)")
    p.add_argument("--out", type=Path, required=True, help="markdown file to write")
    p.add_argument("--workers", type=int, default=2, help="workers of the projected table (default 2)")
    p.add_argument("--grid-size", type=int, default=270, help="points of the full grid (default 270: KW 9 x 6 x 5)")
    p.add_argument("--target-min", type=float, default=20.0, help="whole-table target in minutes (default 20)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args: argparse.Namespace = parser().parse_args(argv)
    if args.workers < 1 or args.grid_size < 1 or not args.target_min > 0:
        fail("--workers, --grid-size and --target-min must be positive")
    try:
        tables = [(str(d), read_rows(d)) for d in args.tables]
    except ValueError as exc:
        fail(str(exc))
    lines = ["# Gait table time split (issue 16 item 3)", "",
             "`python -m problems.gaits.table_time " + " ".join(str(d) for d in args.tables) + f" --out {args.out}`", ""]
    for name, rows in tables:
        lines += table_section(name, rows, args.grid_size, args.workers, 60 * args.target_min)
    with atomic_path(args.out) as tmp:
        tmp.write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
