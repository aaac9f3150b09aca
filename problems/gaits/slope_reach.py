"""How far uphill a gait table's gaits can be continued: ``python -m problems.gaits.slope_reach``.

From each solved point of a table at one slope (default +2.15 deg, the row below the KW
table's +4.3 deg column), the table's own search (:func:`problems.gaits.table_points.search_point`:
its settings and knee sequences, warm from the last solved step's payload with its
multipliers) is repeated at rising slopes, same speed and step length: steps of ``--step``
deg up to ``--to``, a failed step halved (``--halvings`` times) from the last solved slope.
With ``--knee-sequence winner`` only the start row's own sequence climbs (its iterate and
multipliers, the step's whole budget), which says where that family ends rather than
splitting the budget with a sequence that has no solved neighbour. Recorded per start
point: the highest slope solved (both gates, as in the table), the first that failed, and
per step every candidate's IPOPT status and each control's value, bound and bound
multiplier at its final iterate (:func:`problems.gaits.bound_check.candidate_report`).

Why: issue 16 item 2 asks every unsolved point to carry the physical reason in numbers.
Solving each +4.3 deg point directly costs up to 240 s per knee sequence; the ladder says
per point where the thesis family stops and which bound pushes harder as the slope rises
(the multiplier of a lower bound: the cost's decrease per unit the control could go below
it; N m/rad for stiffnesses, N m s/rad for dampers). Units: speed km/h, step length m,
slope deg uphill, times s. ``--axis speed`` climbs the speed instead (km/h, same slope
and step length: along the +4.3 deg column from its slow solved gaits, where the table's
faster points failed). Output: one JSON per start point (atomic write) in ``--out``,
``summary.txt`` rebuilt from all of them, one line per point on stdout. Points already
written are skipped (a later run resumes); ``--max-seconds`` stops starting steps.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable, Sequence

import numpy as np

from ocp.sweep_store import load_payload, payload_name
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail, output_dir_problem
from problems.gaits.bound_check import candidate_report, parse_point, strict_json
from problems.gaits.candidates import candidate_requests
from problems.gaits.stored import read_table, table_config
from problems.gaits.table_points import (AXES, pack_payload, point_request, search_point, unpack_duals,
                                         unpack_payload_sources)

PASSIVE = ("kK1", "dK1", "dTo")
"""The passive-element controls whose lower bound 0 the KW table keeps (issue 16 item 2)."""


UNIT = {"slope_deg": "deg", "speed_kmh": "kmh"}
"""The unit suffix of a ladder report's keys per climbable axis."""


def ladder_next(solved: float, failed: float | None, step: float, top: float, halvings_left: int) -> float | None:
    """The next slope to try (deg): ``step`` above the last solved slope (capped at ``top``)
    while nothing failed; after a failure at ``failed``, midway between ``solved`` and it
    while halvings are left; None when done."""
    if failed is None:
        return None if solved >= top - 1e-9 else min(top, round(solved + step, 6))
    return None if halvings_left <= 0 else round(0.5 * (solved + failed), 6)


def passive_summary(entry: dict | None) -> dict[str, Any]:
    """Per passive control of a candidate report: value, which bound it is on, multiplier."""
    if not entry or not entry.get("tried"):
        return {}
    return {n: {k: entry["controls"][n][k] for k in ("value", "on_bound", "multiplier")}
            for n in PASSIVE if n in entry["controls"]}


def winner_only(payload, sequences: tuple[str, ...], sequence: str):
    """The table payload ``payload`` of a point whose candidates were ``sequences``, re-packed
    for a search of ``sequence`` alone: its iterate and, when stored for it, its
    multipliers (``pack_payload``'s layout with one candidate)."""
    point, found = unpack_payload_sources(payload)
    k = sequences.index(sequence)
    if k >= len(found) or found[k] is None:
        raise ValueError(f"the stored payload has no {sequence} iterate")
    duals = unpack_duals(payload)
    lam_g, lam_x = (duals[1], duals[2]) if duals is not None and duals[0] == k else (np.zeros(0), np.zeros(0))
    return pack_payload(point, [SimpleNamespace(w=found[k][1], lam_g=lam_g, lam_x=lam_x)], [None], 0)


def climb(config, start: dict, warm, step: float, top: float, halvings: int, budget_s: float,
          deadline: float, search: Callable = search_point, axis: str = "slope_deg") -> dict[str, Any] | None:
    """The ladder along ``axis`` (an ``AXES`` name: slope_deg by default, or speed_kmh at
    a fixed slope) from the solved point ``start`` (its table payload ``warm``); None
    when ``deadline`` (perf_counter) is reached before the ladder ends (nothing written).
    Each step is keyed by ``axis``; the report's ``step_/to_/highest_solved_/lowest_failed_``
    keys end in the axis unit (``UNIT``: deg, kmh)."""
    bounds = {name: (float(lo), float(hi)) for name, (lo, hi) in config.walker.control_bounds.items()}
    solved_slope, failed_slope, left, steps = start[axis], None, halvings, []
    while (slope := ladder_next(solved_slope, failed_slope, step, top, left)) is not None:
        if deadline - time.perf_counter() < budget_s:
            return None
        if failed_slope is not None:
            left -= 1
        point = dict(start, **{axis: slope})
        t0 = time.perf_counter()
        gait, results, starts, carried = search(dataclasses.replace(config, max_point_s=budget_s), point, warm)
        entries = [candidate_report(c, r, s, bounds)
                   for c, r, s in zip(candidate_requests(point_request(config, point)), results, starts)]
        winner = next((k for k, r in enumerate(results) if r is gait), None)
        steps.append({axis: slope, "status": gait.status, "reason": gait.reason,
                      "knee_sequence": gait.request.knee_sequence if gait.status == "solved" else None,
                      "cost": gait.solution.cost if gait.status == "solved" else None,
                      "wall_time_s": time.perf_counter() - t0, "candidates": entries})
        if gait.status == "solved":
            solutions = [None if r is None else getattr(r, "solution", r) for r in results]
            warm = pack_payload(point, solutions, carried, winner)
            solved_slope = slope
        else:
            failed_slope = slope
    best = next((s for s in reversed(steps) if s["status"] == "solved"), None)
    first_fail = next((s for s in steps if s["status"] != "solved"), None)
    unit = UNIT[axis]
    return {"start": start, "axis": axis, f"step_{unit}": step, f"to_{unit}": top, "budget_s": budget_s,
            f"highest_solved_{unit}": solved_slope, f"lowest_failed_{unit}": failed_slope,
            "passive_at_highest": passive_summary(best and next(
                (e for e in best["candidates"] if e["knee_sequence"] == best["knee_sequence"]), None)),
            "passive_at_first_failure": {e["knee_sequence"]: passive_summary(e)
                                         for e in (first_fail or {}).get("candidates", []) if e.get("tried")},
            "steps": steps}


def point_name(point: dict) -> str:
    """The JSON file name of a start point: KMH_M_+DEG.json."""
    return f"{point['speed_kmh']:g}_{point['step_length_m']:g}_{point['slope_deg']:+g}.json"


def summary_line(report: dict) -> str:
    """One line: the start point, the highest slope (or speed) solved, the first failed and
    the passive controls' multipliers at the highest solved step."""
    s = report["start"]
    axis = report.get("axis", "slope_deg")
    unit = UNIT[axis]
    fmt = (lambda v: f"{v:+.3g} deg") if axis == "slope_deg" else (lambda v: f"{v:.3g} km/h")
    passive = report["passive_at_highest"]
    parts = [f"{n}={v['value']:.3g}{' (' + v['on_bound'] + ')' if v['on_bound'] else ''}"
             + ("" if v["multiplier"] is None else f" mult {v['multiplier']:.3g}") for n, v in passive.items()]
    failed = report[f"lowest_failed_{unit}"]
    return (f"{s['speed_kmh']:g} km/h {s['step_length_m']:g} m from {s['slope_deg']:+g} deg: highest solved "
            f"{fmt(report[f'highest_solved_{unit}'])}, " + ("none failed" if failed is None else
                                                          f"failed at {fmt(failed)}")
            + (f"; at the highest: {', '.join(parts)}" if parts else ""))


def write_summary(out: Path) -> None:
    """``out/summary.txt``: one ``summary_line`` per start point's JSON in ``out`` (atomic)."""
    lines = [summary_line(json.loads(p.read_text(encoding="utf-8"))) for p in sorted(out.glob("*.json"))]
    with atomic_path(out / "summary.txt") as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")


def parser() -> Parser:
    p = Parser(prog="python -m problems.gaits.slope_reach", description=__doc__.split("\n\n")[1],
               epilog="example: python -m problems.gaits.slope_reach --start 5,0.7,2.15 --max-seconds 400")
    p.add_argument("--table", type=Path, default=Path("results/gaits/kneed"),
                   help="table directory (table.csv, table.warm/); default results/gaits/kneed")
    p.add_argument("--start", action="append", default=[],
                   help="a solved point KMH,M,DEG (km/h, m, deg uphill) to climb from; repeatable; default: every "
                        "solved point at --from-slope, nearest 5 km/h 0.7 m first")
    p.add_argument("--from-slope", type=float, default=2.15, help="slope (deg) of the default start points: 2.15")
    p.add_argument("--axis", choices=("slope", "speed"), default="slope",
                   help="what rises: slope (deg, same speed and step length; default) or speed (km/h, same "
                        "slope and step length: e.g. along the +4.3 deg column from its slow solved gaits)")
    p.add_argument("--to", type=float, default=4.3, help="highest slope (deg) or speed (km/h) to try; default 4.3")
    p.add_argument("--step", type=float, default=0.5, help="slope (deg) or speed (km/h) step between tries; "
                                                           "default 0.5")
    p.add_argument("--halvings", type=int, default=1, help="halvings of a failed step (>= 0); default 1")
    p.add_argument("--knee-sequence", choices=("table", "winner"), default="table",
                   help="table: every knee sequence of the table's setting at each step, as the table searches; "
                        "winner: only the start row's own (winning) sequence, from its iterate and multipliers "
                        "(the whole budget for it); default table")
    p.add_argument("--budget", type=float, default=60.0, help="wall-time budget per step in s (all knee sequences); "
                                                              "default 60")
    p.add_argument("--max-seconds", type=float, default=math.inf,
                   help="no step starts later than this many s after the start (the point in flight is dropped, "
                        "redone by the next run); default none")
    p.add_argument("--out", type=Path, help="output directory (default TABLE/slope_reach)")
    return p


def start_points(table, args) -> list[dict]:
    """The ``--start`` points, else every solved row at ``--from-slope``, nearest 5 km/h 0.7 m first."""
    if args.start:
        return [parse_point(text, "--start") for text in args.start]
    rows = [k for k in range(len(table["status"]))
            if table["status"][k] == "solved" and abs(float(table["slope_deg"][k]) - args.from_slope) < 1e-9]
    points = [{a: float(table[a][k]) for a in AXES} for k in rows]
    return sorted(points, key=lambda p: (abs(p["speed_kmh"] - 5) / 0.5 + abs(p["step_length_m"] - 0.7) / 0.1,
                                         p["speed_kmh"], p["step_length_m"]))


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    t_start = time.perf_counter()
    if not (args.table / "table.csv").is_file():
        fail(f"{args.table / 'table.csv'} does not exist")
    try:
        table = read_table(args.table / "table.csv")
        starts = start_points(table, args)
    except ValueError as exc:
        fail(str(exc))
    if not all(math.isfinite(v) and v > 0 for v in (args.step, args.budget)) or args.halvings < 0 \
            or not math.isfinite(args.to) or math.isnan(args.max_seconds):
        fail("--step and --budget must be positive numbers, --halvings >= 0, --to finite")
    missing = [p for p in starts if not (args.table / "table.warm" / payload_name(p)).is_file()]
    if missing:
        fail(f"--start {missing[0]['speed_kmh']:g},{missing[0]['step_length_m']:g},{missing[0]['slope_deg']:g}: "
             f"no stored optimum in {args.table / 'table.warm'} (not a solved point of the table)")
    axis = {"slope": "slope_deg", "speed": "speed_kmh"}[args.axis]
    if any(p[axis] >= args.to for p in starts):
        fail(f"--to {args.to:g} must be above every start point's {args.axis}")
    out = args.out or args.table / ("slope_reach" if args.axis == "slope" else "speed_reach")
    if problem := output_dir_problem(out):
        fail(problem)
    config = table_config(table, "kneed")
    sequences = config.walker.candidates(config.knee_sequence)
    out.mkdir(parents=True, exist_ok=True)
    for start in starts:
        path = out / point_name(start)
        if path.exists():
            continue
        warm, climber = load_payload(args.table / "table.warm" / payload_name(start)), config
        if args.knee_sequence == "winner":
            k = next(k for k in range(len(table["status"])) if all(abs(float(table[a][k]) - start[a]) < 1e-9
                                                                    for a in AXES))
            climber = dataclasses.replace(config, knee_sequence=str(table["knee_sequence"][k]))
            warm = winner_only(warm, sequences, climber.knee_sequence)
        report = climb(climber, start, warm, args.step, args.to, args.halvings, args.budget,
                       t_start + args.max_seconds, axis=axis)
        if report is None:
            print(f"stopped: --max-seconds {args.max_seconds:g} reached before {path.name} was done")
            break
        report["settings"] = dict(dataclasses.asdict(climber), climb_knee_sequence=args.knee_sequence)
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(strict_json(report), indent=1, allow_nan=False) + "\n", encoding="utf-8")
        write_summary(out)
        print(summary_line(report), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
