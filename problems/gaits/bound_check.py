"""Which control bounds bind where a gait table's point fails: ``python -m problems.gaits.bound_check``.

A failed table row says which controls ended *on* a bound (by value, the judge's
reason), not how hard each bound pushes. This check repeats the point's search exactly as
the table ran it (:func:`problems.gaits.table_points.search_point`: the table's settings,
the same warm start from a solved neighbour's stored payload, the scheduler's budget) and
reports, for every candidate knee sequence, IPOPT's status and each control's value and
bound multiplier (``lam_x`` on the control block) at the candidate's final iterate.

Why: issue 16 item 2 asks for the physical reason in numbers where the thesis family
cannot walk (the +4.3 deg column: are the passive-element bounds kK1, dK1, dTo >= 0 what
stops it?). A multiplier is the cost's sensitivity to the bound (cost units per control
unit: N m/rad for stiffnesses, N m s/rad for dampers); negative: the lower bound pushes,
positive: the upper. At a failed solve's last iterate it is IPOPT's current estimate, not a
KKT certificate; a growing multiplier along a continuation is the usual sign of a bound
the optimum wants to cross. Output: one JSON file (atomic write) and one line per
candidate on stdout.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ocp.hybrid import step_layout
from ocp.sweep_store import load_payload, payload_name
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail, output_problem
from problems.gaits.candidates import candidate_requests
from problems.gaits.judge import Gait
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, table_config
from problems.gaits.table_points import AXES, point_request, search_point
from problems.gaits.table_schedule import FIRST_PASS_S

BOUND_TOL = 1e-6
"""A control within this of a bound is reported as on it (the table's ``bound_activity``)."""


def parse_point(text: str, what: str) -> dict[str, float]:
    """'km/h,m,deg' -> the table's point dict; raises ValueError with a one-line message."""
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{what}: expected KMH,M,DEG as numbers, got {text!r}") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what}: expected three finite numbers KMH,M,DEG, got {text!r}")
    return dict(zip(AXES, values))


def control_block(request, vector: np.ndarray) -> dict[str, float] | None:
    """Control name -> its entry of ``vector`` (an NLP iterate or its bound multipliers
    ``lam_x``) for ``request``'s NLP, or None when the vector is of another mesh."""
    model = request.build_model()
    layout = step_layout(step_problem(request, model, request.intervals))
    vector = np.asarray(vector, dtype=float).ravel()
    if vector.size != layout.size:
        return None
    return dict(zip(model.control_names, np.ravel(layout.unpack(vector)["P"]).tolist()))


def candidate_report(request, result, start: str, bounds: dict[str, tuple[float, float]]) -> dict[str, Any]:
    """One candidate's outcome: start, IPOPT status, cost, the judge's verdict, and per
    control its value, its bounds, whether it is on one and its multiplier."""
    if result is None:
        return {"knee_sequence": request.knee_sequence, "start": start, "tried": False}
    solution = result.solution if isinstance(result, Gait) else result
    if isinstance(result, Gait):
        request = result.request                  # the mesh the search ended on
    values = control_block(request, solution.w) or {}
    multipliers = control_block(request, solution.lam_x) if solution.lam_x.size else None
    controls = {}
    for name, (lo, hi) in bounds.items():
        value = values.get(name, math.nan)
        side = "lower" if abs(value - lo) <= BOUND_TOL else "upper" if abs(value - hi) <= BOUND_TOL else ""
        controls[name] = {"value": value, "bounds": [lo, hi], "on_bound": side,
                          "multiplier": None if multipliers is None else multipliers[name]}
    return {"knee_sequence": request.knee_sequence, "start": start, "tried": True, "ipopt_status": solution.status,
            "iterations": solution.iterations, "cost": solution.cost, "solve_s": solution.wall_time,
            "judge": (result.status + (f" ({result.reason})" if result.reason else "")) if isinstance(result, Gait)
            else "not judged", "controls": controls}


def strict_json(value):
    """``value`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def candidate_line(entry: dict) -> str:
    """One stdout line: sequence, IPOPT status, cost and the controls on a bound with
    their multipliers (or the largest |multiplier| when none is on a bound)."""
    if not entry["tried"]:
        return f"{entry['knee_sequence']}: {entry['start']}"
    controls = entry["controls"]
    shown = [n for n, c in controls.items() if c["on_bound"]]
    if not shown:
        shown = sorted((n for n in controls if controls[n]["multiplier"] is not None),
                       key=lambda n: -abs(controls[n]["multiplier"]))[:3]
    parts = [f"{n}={controls[n]['value']:.3g}" + (f" ({controls[n]['on_bound']})" if controls[n]["on_bound"] else "")
             + ("" if controls[n]["multiplier"] is None else f" multiplier {controls[n]['multiplier']:.3g}")
             for n in shown]
    return (f"{entry['knee_sequence']} {entry['start']}: IPOPT {entry['ipopt_status']}, {entry['iterations']} "
            f"iterations, cost {entry['cost']:.4g}; {', '.join(parts) or 'no multipliers'}")


def parser() -> Parser:
    p = Parser(prog="python -m problems.gaits.bound_check", description=__doc__.split("\n\n")[1],
               epilog="example: python -m problems.gaits.bound_check --point 5,0.7,4.3 --start 5,0.7,2.15")
    p.add_argument("--table", type=Path, default=Path("results/gaits/kneed"),
                   help="table directory (table.csv, table.warm/); default results/gaits/kneed")
    p.add_argument("--point", required=True, help="the point to check as KMH,M,DEG (km/h, m, degrees uphill)")
    p.add_argument("--start", required=True,
                   help="a solved point of the table as KMH,M,DEG whose stored optimum starts the search")
    p.add_argument("--budget", type=float, default=FIRST_PASS_S,
                   help=f"the point's wall-time budget in s (default {FIRST_PASS_S:g}: the table scheduler's first pass)")
    p.add_argument("--out", type=Path, help="JSON output (default TABLE/bound_check/KMH_M_DEG.json)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        point = parse_point(args.point, "--point")
        source = parse_point(args.start, "--start")
    except ValueError as exc:
        fail(str(exc))
    if not (math.isfinite(args.budget) and args.budget > 0):
        fail(f"--budget must be a positive number of seconds, got {args.budget}")
    csv_path = args.table / "table.csv"
    if not csv_path.is_file():
        fail(f"{csv_path} does not exist")
    payload_path = args.table / "table.warm" / payload_name(source)
    if not payload_path.is_file():
        fail(f"--start {args.start}: no stored optimum in {args.table / 'table.warm'} (not a solved point of the table)")
    out = args.out or args.table / "bound_check" / f"{point['speed_kmh']:g}_{point['step_length_m']:g}_{point['slope_deg']:+g}.json"
    if problem := output_problem(out):
        fail(problem)
    try:
        table = read_table(csv_path)
        warm = load_payload(payload_path)
    except ValueError as exc:
        fail(str(exc))
    config = dataclasses.replace(table_config(table, "kneed"), max_point_s=args.budget)
    start = time.perf_counter()
    gait, results, starts, _ = search_point(config, point, warm)
    wall = time.perf_counter() - start
    bounds = {name: (float(lo), float(hi)) for name, (lo, hi) in config.walker.control_bounds.items()}
    entries = [candidate_report(c, r, s, bounds)
               for c, r, s in zip(candidate_requests(point_request(config, point)), results, starts)]
    report = {"point": point, "start": source, "budget_s": args.budget, "wall_time_s": wall,
              "status": gait.status, "reason": gait.reason, "settings": dataclasses.asdict(config),
              "candidates": entries}
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out) as tmp:
        tmp.write_text(json.dumps(strict_json(report), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    print(f"{point['speed_kmh']:g} km/h, {point['step_length_m']:g} m, {point['slope_deg']:+g} deg: {gait.status} "
          f"({wall:.1f} s)")
    for entry in entries:
        print("  " + candidate_line(entry))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
