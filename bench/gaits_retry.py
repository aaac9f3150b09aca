"""Which retry solves failed Kneed Walker table points (issue 16 item 2): for a sample of
the committed table's failed points, side by side on one machine in one process, from the
same start (the solved grid neighbour nearest the point, same slope first; its winning
knee sequence's optimum and multipliers):

* ``table`` (``--kinds``): ``strategy.search`` as the table calls it (direct warm solve,
  then its fixed continuation), capped at ``--cap`` s;
* ``fixed``: the ladder retry stage's climb (``problems.gaits.table_ladder.climb``: rungs of
  at most 0.25 km/h, 0.05 m, 0.54 deg, each warm from the last, stopped at the first rung
  that does not converge; no wall cap);
* ``adaptive`` (in the committed results only): the adaptive ladder of 2c05289's
  ``problems.gaits.ladder`` (direct jump first, halving and doubling, a rung accepted only
  if its transcription re-simulates within 1e-3), removed after that run: it solved 2 of
  5 points where ``fixed`` solved 4 (one ladder: ``table_ladder.climb``);

each converged end refined (``strategy.refine``, as the ladder stage does) and judged as
the table judges (``problems.gaits.judge.judge``: converged, transcription and refined
orbit re-simulate within 1e-4, speed and step length within 1e-3). Wall times are under
the shared machine's load (recorded); iterations are not.

``python -m bench.gaits_retry --point 4.5,0.6,4.3 [--point ...] [--kinds table,fixed] [--cap 600]`` adds the
points to results/bench/gaits_retry.json (rewritten after every attempt) and writes the .md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ocp.solve import SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits.judge import judge
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, stored_duals, stored_iterate, table_config
from problems.gaits.strategy import MAX_REFINEMENTS, WARM_MAX_ITER, refine, search
from problems.gaits.table_ladder import climb

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "results" / "gaits" / "kneed" / "table.csv"
AXES = ("speed_kmh", "step_length_m", "slope_deg")
KINDS = ("table", "fixed")


def _rows(table) -> dict[tuple, int]:
    return {tuple(float(table[a][k]) for a in AXES): k for k in range(len(table["status"]))}


def _grid(table) -> list[tuple[float, ...]]:
    return [tuple(sorted(set(float(v) for v in table[a]))) for a in AXES]


def _verdict(found, t0: float) -> dict:
    """The judge's verdict on ``found`` (request, model, problem, solution) after the ladder
    stage's mesh refinement, with the attempt's wall time since ``t0``."""
    found = refine(*found, SolverOptions(max_iter=WARM_MAX_ITER), MAX_REFINEMENTS) if found[3].success else found
    gait = judge(*found)
    return dict(status=gait.status, reason=gait.reason[:300], ipopt=gait.solution.status,
                cost=float(gait.solution.cost), transcription_error=float(gait.transcription_error),
                intervals=gait.request.intervals, knee_sequence=gait.request.knee_sequence,
                max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None,
                wall_s=time.perf_counter() - t0)


def neighbours(table, point: tuple) -> list[tuple]:
    """The solved grid neighbours of ``point`` (one step along one axis), same slope first."""
    grid, rows = _grid(table), _rows(table)
    found = []
    for axis, values in enumerate(grid):
        i = values.index(point[axis])
        for j in (i - 1, i + 1):
            if 0 <= j < len(values):
                other = tuple(values[j] if a == axis else point[a] for a in range(3))
                if table["status"][rows[other]] == "solved":
                    found.append((axis == 2, axis, other))
    return [p for *_, p in sorted(found)]


def _start(table, point: tuple):
    """(request, iterate, duals) of the table's winning sequence at the solved ``point``."""
    config = table_config(table, "kneed")
    k = _rows(table)[point]
    warm = TABLE.with_suffix(".warm")
    request, w = stored_iterate(warm, table, k, config)
    return request, w, stored_duals(warm, table, k, config).get(request.knee_sequence)


def attempt(table, kind: str, point: tuple, source: tuple, cap: float) -> dict:
    """One retry of ``point`` from ``source`` (module docstring), judged."""
    start, w, duals = _start(table, source)
    goal = dataclasses.replace(start, speed_kmh=point[0], step_length=point[1], slope_deg=point[2])
    options = SolverOptions(max_iter=WARM_MAX_ITER, extra={"max_wall_time": cap})
    record = dict(kind=kind, source=list(source), knee_sequence=start.knee_sequence, loadavg=os.getloadavg())
    t0 = time.perf_counter()
    if kind == "table":
        found = search(goal, w, start, options, cold_fallback=False, refinements=0, warm_duals=duals)
        record.update(_verdict(found, t0), iterations=found[3].iterations)
    else:
        config = table_config(table, "kneed")
        names = dict(zip(AXES, source)), dict(zip(AXES, point))
        solution, lines = climb(config, names[0], start.knee_sequence, w, duals, names[1])
        record.update(rungs=len(lines), evidence="; ".join(lines)[:1500],
                      iterations=sum(int(t.split(" iterations")[0].rsplit(" ", 1)[1]) for t in lines))
        if solution is None:
            record.update(status="failed", wall_s=time.perf_counter() - t0)
        else:
            model = goal.build_model()
            record.update(_verdict((goal, model, step_problem(goal, model, goal.intervals), solution), t0))
    print(f"{point} {kind} from {source}: {record['status']}, {record['iterations']} its, "
          f"{record['wall_s']:.1f} s", file=sys.stderr)
    return record


def markdown(points: list[dict]) -> str:
    lines = ["# Retries of failed KW table points side by side", "",
             "`python -m bench.gaits_retry` (see its docstring). Table: `results/gaits/kneed/table.csv` (its failed "
             "rows). Each attempt from the same solved neighbour's optimum; IPOPT iterations summed over its solves "
             "(load-free), wall times under the shared machine's load (1-minute load average at each start).", "",
             "| point km/h, m, deg | from | retry | rungs | verdict | IPOPT its | wall s | load | transcription | "
             "intervals | cost | max mult. |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    totals: dict[str, list] = {}
    for p in points:
        for a in p["attempts"]:
            te, mf = a.get("transcription_error"), a.get("max_floquet")
            totals.setdefault(a["kind"], []).append(a)
            lines.append(
                f"| {', '.join(f'{v:g}' for v in p['point'])} | {', '.join(f'{v:g}' for v in a['source'])} | "
                f"{a['kind']} | {a.get('rungs', '-')} | {a['status']} | {a['iterations']} | {a['wall_s']:.1f} | "
                f"{a['loadavg'][0]:.1f} | {'-' if te is None else f'{te:.2g}'} | {a.get('intervals', '-')} | "
                f"{a.get('cost', math.nan):.4g} | {'-' if mf is None else f'{mf:.3g}'} |")
    lines.append("")
    for kind, rows in totals.items():
        solved = [a for a in rows if a["status"] == "solved"]
        lines.append(f"- {kind}: {len(solved)} of {len(rows)} solved; IPOPT iterations {sum(a['iterations'] for a in rows)}, "
                     f"wall {sum(a['wall_s'] for a in rows):.0f} s in all")
    lines += ["", "Rungs:", ""]
    for p in points:
        for a in p["attempts"]:
            if "evidence" in a:
                lines.append(f"- {', '.join(f'{v:g}' for v in p['point'])} {a['kind']}: {a['evidence']}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_retry", description=__doc__.split("\n\n")[0])
    p.add_argument("--point", action="append", default=[], metavar="KMH,M,DEG", help="a failed point of the table")
    p.add_argument("--cap", type=float, default=600.0, help="wall-time budget (s) of a table attempt (default 600)")
    p.add_argument("--kinds", default="fixed", help="comma-separated: table, fixed (default fixed)")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "gaits_retry.json")
    args = p.parse_args(argv)
    table = read_table(TABLE)
    try:
        points = [tuple(float(v) for v in text.split(",")) for text in args.point]
        if any(len(q) != 3 or q not in _rows(table) or table["status"][_rows(table)[q]] == "solved" for q in points):
            raise ValueError("each --point is KMH,M,DEG of a failed point of the table")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    kinds = args.kinds.split(",")
    if not kinds or any(k not in KINDS for k in kinds):
        print(f"error: --kinds takes {', '.join(KINDS)}", file=sys.stderr)
        return 2
    done = json.loads(args.out.read_text()) if args.out.exists() else []
    for point in points:
        near = neighbours(table, point)
        if not near:
            print(f"{point}: no solved grid neighbour", file=sys.stderr)
            continue
        done = [d for d in done if tuple(d["point"]) != point]
        done.append(dict(point=list(point), attempts=[]))
        for kind in kinds:
            done[-1]["attempts"].append(attempt(table, kind, point, near[0], args.cap))
            with atomic_path(args.out) as tmp:
                tmp.write_text(json.dumps(done, indent=1, default=float) + "\n")
            with atomic_path(args.out.with_suffix(".md")) as tmp:
                tmp.write_text(markdown(done))
    return 0


if __name__ == "__main__":
    sys.exit(main())
