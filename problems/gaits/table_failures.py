"""What the unsolved rows of a gait table tried and what each gave, by cluster (issue 16
item 2): ``python -m problems.gaits.table_failures DIR [--out FILE.md]``.

Reads ``DIR/table.csv`` and, for every unsolved row, every attempt its evidence records
(the latest first, earlier ones after ' || '): each knee sequence's part of the table's
first pass (``SEQ warm from ...``), of the ladder stage (``SEQ ladder from ...``) and of
the touch stage, classified by what it gave:

* ``another orbit``: IPOPT converged at the point, but the exact hybrid flow from the
  transcription's first state re-simulates with an error >= 1 (rad, rad/s): it takes
  other events (on the KW table mostly a swing foot that grazes the ground as the legs
  pass, a step of ~0 m: ``bench.gaits_scuff``);
* ``near``: converged, the error in (1e-4, 1);
* ``not converged``: IPOPT ended otherwise (its status), or a ladder's rung failed even
  halved (``ladder stopped``);
* ``not tried`` / ``hard limit`` (the worker was ended; its journal is the evidence).

Per cluster (slope, and speed band: slow 3-4, middle 4.5-5.5, fast 6-7 km/h) it writes
how many rows, which methods were tried on how many of them, the least transcription
error any converged attempt reached (median and min over rows), and the controls found on
a bound in the verdicts (a control at its bound is a limit that binds: the KW gains are
passive, >= 0). Then, for the two big clusters (``BINDING``), what binds in numbers: the
passive bounds and their multipliers at the solved optima on the cluster's edge
(``table_edge.edge_lines``) and, for the Kneed Walker, the continuations towards +4.3 deg
of ``bench.gaits_uphill`` (``results/bench/gaits_uphill.md``), the relaxed-damper chains of
``bench.gaits_chain`` at unsolved rows (``results/bench/gaits_chain.md``) and the slope reach
(``DIR/slope_reach/summary.txt``); last, every unsolved row: each start tried, how far a
ladder got and what each knee sequence gave, and gaits-nlp's physical reason where its
chains reached the row (``table_starts``). Nothing is solved; the input is only read.
"""

from __future__ import annotations

import csv
import statistics
import sys
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail
from problems.gaits.table_edge import continuation_lines, damper_lines, edge_lines, reach_lines
from problems.gaits.table_failures_parts import BOUND, method_of, outcome
from problems.gaits.table_points import TableConfig
from problems.gaits.table_starts import attempts, reasons

BANDS = (("slow 3-4 km/h", 3.0, 4.0), ("middle 4.5-5.5 km/h", 4.5, 5.5), ("fast 6-7 km/h", 6.0, 7.0))
BINDING = (("+4.3 deg at 4.5-7 km/h", (4.3,), 4.5, 7.0), ("slow downhill, -4.3 and -2.15 deg at 3-4 km/h", (-4.3, -2.15), 3.0, 4.0))
"""The clusters whose binding limits the report gives: (name, slopes deg, speeds km/h from, to)."""
UPHILL = Path(__file__).resolve().parents[2] / "results" / "bench" / "gaits_uphill.md"
REACH = UPHILL.with_name("gaits_reach.md")
CHAINS = UPHILL.with_name("gaits_chain.md")


def row_summary(row: Mapping[str, str]) -> dict:
    """An unsolved row's methods tried (method -> outcome classes), least converged
    transcription error (None if no attempt converged) and controls on a bound."""
    methods: dict[str, list[str]] = {}
    best = None
    for chunk in row.get("evidence", "").split(" || "):
        for part in chunk.split(" | "):
            method = method_of(part)
            if method is None:
                continue
            kind, error = outcome(part)
            methods.setdefault(method, []).append(kind)
            if error is not None and kind in ("another orbit", "near"):
                best = error if best is None else min(best, error)
    bounds = {f"{name} ({side})" for name, side in BOUND.findall(row.get("evidence", ""))}
    return {"methods": methods, "best": best, "bounds": bounds}


def _ranked(counter: Counter) -> list[tuple[str, int]]:
    """``counter``'s items, most common first and ties in name order (not in insertion
    order: the bounds come from sets, whose order depends on ``PYTHONHASHSEED``)."""
    return sorted(counter.items(), key=lambda item: (-item[1], item[0]))


def cluster_of(row: Mapping[str, str]) -> tuple[float, str]:
    """(slope deg, speed band) of a row."""
    speed = float(row["speed_kmh"])
    band = next(name for name, low, high in BANDS if low - 1e-9 <= speed <= high + 1e-9)
    return float(row["slope_deg"]), band


def report(rows: Sequence[Mapping[str, str]], source: str) -> str:
    """The markdown report of the table's unsolved rows by cluster."""
    failed = [r for r in rows if r["status"] != "solved"]
    lines = [f"# Unsolved rows of {source}: what was tried, what it gave (issue 16 item 2)", "",
             f"`python -m problems.gaits.table_failures {Path(source).parent}` (see its docstring). "
             f"{len(failed)} of {len(rows)} rows unsolved.", "",
             "| slope deg | speeds | unsolved / rows | methods tried (rows) | outcomes (attempts) | least converged "
             "transcription error: median (min) | controls on a bound (rows) |",
             "|---|---|---|---|---|---|---|"]
    clusters: dict[tuple[float, str], list] = {}
    for r in rows:
        clusters.setdefault(cluster_of(r), []).append(r)
    for key in sorted(clusters, key=lambda k: (k[0], [b[0] for b in BANDS].index(k[1]))):
        group = [r for r in clusters[key] if r["status"] != "solved"]
        if not group:
            continue
        summaries = [row_summary(r) for r in group]
        tried = Counter(m for s in summaries for m in s["methods"])
        kinds = Counter(k for s in summaries for ks in s["methods"].values() for k in ks)
        best = sorted(s["best"] for s in summaries if s["best"] is not None)
        bounds = Counter(b for s in summaries for b in s["bounds"])
        least = f"{statistics.median(best):.2g} ({best[0]:.2g}); {len(group) - len(best)} never converged" if best \
            else f"none converged ({len(group)} rows)"
        lines.append(f"| {key[0]:g} | {key[1]} | {len(group)} / {len(clusters[key])} | "
                     + ", ".join(f"{m} {n}" for m, n in sorted(tried.items())) + " | "
                     + ", ".join(f"{k} {n}" for k, n in kinds.most_common()) + f" | {least} | "
                     + ", ".join(f"{b} {n}" for b, n in _ranked(bounds)[:4]) + " |")
    every = sum(all(m in row_summary(r)["methods"] for m in ("first pass strike-release", "ladder strike-release"))
                for r in failed)
    lines += ["", f"Unsolved rows tried by both the first pass and a ladder (strike-release): {every} of {len(failed)}."]
    return "\n".join(lines) + "\n"


def binding_lines(directory: Path, rows: Sequence[Mapping[str, str]], uphill: Path = UPHILL) -> list[str]:
    """The report's section on what binds in the ``BINDING`` clusters (module docstring);
    [] for a table without the Kneed Walker's passive controls."""
    if "control_kK1" not in rows[0]:
        return []
    failed = [r for r in rows if r["status"] != "solved"]
    clusters = {name: [r for r in failed if any(abs(float(r["slope_deg"]) - s) < 1e-6 for s in slopes)
                       and low - 1e-9 <= float(r["speed_kmh"]) <= high + 1e-9] for name, slopes, low, high in BINDING}
    first = rows[0]
    config = TableConfig("kneed", first.get("method") or "radau5", int(first.get("intervals") or 0),
                         first.get("knee_sequence_setting") or "thesis")
    lines = ["", "## What binds: the passive elements' bounds (kK1, dK1, dTo >= 0)", "",
             "At the solved optima stored in `table.warm/` (the winning sequence's iterate and IPOPT bound multipliers: "
             "the cost's sensitivity to the bound; a large one is a bound the optimum wants to cross, i.e. a negative "
             "stiffness or damping, an active element), the solved grid neighbours of each cluster's failed rows (its "
             "edge) beside every other solved row (`problems.gaits.table_edge`):", "",
             *edge_lines(directory, config, rows, clusters)]
    steps = continuation_lines(uphill)
    if steps:
        lines += ["", f"Continuations towards +4.3 deg, one warm IPOPT solve per step (`python -m bench.gaits_uphill`, "
                  f"`{uphill.relative_to(uphill.parents[2]) if len(uphill.parents) > 2 else uphill}`; controls on a "
                  "bound as value (side, bound multiplier)); 'relaxed' lets kK1, dK1 and dTo be negative:", "", *steps]
    chains = reach_lines(REACH, rows)
    if chains:
        lines += ["", "Speed continuations on a fixed slope, each step warm from the last converged optimum, then the judge "
                  "(`python -m bench.gaits_reach`, gaits-nlp, `results/bench/gaits_reach.md`): an exact gait at an "
                  "unsolved row's point shows the point is walkable and what failed is the table's path to it:", "", *chains]
    dampers = damper_lines(CHAINS, rows)
    if dampers:
        lines += ["", "Unsolved rows walked with the dampers' lower bounds relaxed (dK1 >= -10, dTo >= -50; gaits-nlp's "
                  "chains, `python -m bench.gaits_chain`, `results/bench/gaits_chain.md`): a relaxed exact orbit with "
                  "dK1 or dTo < 0 walks with an active damper; the last column says how far the chain raised the lower "
                  "bounds towards 0 and what stopped it ('-': not tried):", "",
                  *dampers]
    reach = Path(directory) / "slope_reach" / "summary.txt"
    if reach.is_file():
        lines += ["", "Slope reach from +2.15 deg (`python -m problems.gaits.slope_reach`, `slope_reach/summary.txt`):",
                  "", *(f"- {line}" for line in reach.read_text(encoding="utf-8").splitlines() if line.strip())]
    return lines


def row_lines(rows: Sequence[Mapping[str, str]], chains: Path | None = None) -> list[str]:
    """One line per unsolved row: each start tried (``table_starts.attempts``: stage, start,
    how far a ladder got, what each knee sequence gave), the least converged transcription
    error, the controls on a bound and the physical reason from gaits-nlp's relaxed-damper
    chains at ``chains`` (``table_starts.reasons``; '-' where they did not reach the row)."""
    why = reasons(chains, rows, chains.with_name("gaits_chain_why.md")) if chains is not None else {}
    lines = ["", "## Every unsolved row", "", "SR strike-release, BC bent-contact; a ladder's part of the way is its "
             "furthest converged rung's (`problems.gaits.table_starts`).", "",
             "| km/h | m | deg | starts tried, latest first: what each gave | least converged transcription error | "
             "controls on a bound | physical reason (relaxed-damper chains) |", "|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: tuple(float(r[a]) for a in ("slope_deg", "speed_kmh", "step_length_m"))):
        if r["status"] == "solved":
            continue
        summary = row_summary(r)
        tried = "; ".join(attempts(r)) or "none recorded"
        best = f"{summary['best']:.2g}" if summary["best"] is not None else "none converged"
        point = tuple(float(r[a]) for a in ("speed_kmh", "step_length_m", "slope_deg"))
        lines.append(f"| {point[0]:g} | {point[1]:g} | {point[2]:g} | {tried} | {best} | "
                     f"{', '.join(sorted(summary['bounds']))} | {why.get(point, '-')} |")
    return lines


def parser() -> Parser:
    """The command line (bad input: one line, exit 2)."""
    p = Parser(prog="python -m problems.gaits.table_failures", description=__doc__.split("\n\n")[0])
    p.add_argument("directory", type=Path, help="table directory (its table.csv)")
    p.add_argument("--out", type=Path, help="markdown file to write (default DIR/failures.md)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Write the report (atomically) and print it; exit 0."""
    args = parser().parse_args(argv)
    path = args.directory / "table.csv"
    if not path.is_file():
        fail(f"{path} does not exist")
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or "evidence" not in rows[0]:
        fail(f"{path} is not a gait table (no evidence column)")
    text = report(rows, str(path)) + "\n".join(binding_lines(args.directory, rows) + row_lines(rows, CHAINS)) + "\n"
    out = args.out or args.directory / "failures.md"
    with atomic_path(out) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
