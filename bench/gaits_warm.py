"""Warm starts with and without the multipliers of the neighbour's optimum.

From the stored strike-release optimum of a point A of the KW table (Radau-5 54): A is
re-solved from its iterate (IPOPT has to rebuild the multipliers: tens of iterations even
at the optimum), then a neighbour B is solved from A's optimum twice, once from the iterate
alone (as the table's warm starts are) and once with A's multipliers
(``problems.gaits.strategy.search(warm_duals=...)``); iterations, IPOPT seconds and costs,
one process, one solver (built once).

``python -m bench.gaits_warm [--table results/gaits/kneed/table.csv]`` writes
``results/bench/gaits_warm.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from ocp.solve import SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits.request import GaitRequest
from problems.gaits.stored import read_table, stored_iterates, table_config
from problems.gaits.strategy import WARM_OPTIONS, cached_solver, nlp_parameters

SEQUENCE = "strike-release"
PAIRS = (((4.5, 0.6, 0.0), (5.0, 0.6, 0.0)), ((4.5, 0.6, 0.0), (4.5, 0.6, -2.15)))
"""(A, B) in (km/h, m, deg)."""
AXES = ("speed_kmh", "step_length_m", "slope_deg")


def _record(solution) -> dict:
    return dict(status=solution.status, iterations=solution.iterations, ipopt_s=solution.wall_time, cost=solution.cost)


def compare(table_path: Path) -> list[dict]:
    table = read_table(table_path)
    out = []
    for a, b in PAIRS:
        k = next(k for k in range(len(table["status"]))
                 if all(math.isclose(float(table[n][k]), v, abs_tol=1e-9) for n, v in zip(AXES, a)))
        config = table_config(table, "kneed", k)
        w = stored_iterates(table_path.with_suffix(".warm"), table, k, config)[SEQUENCE]
        request = GaitRequest(model="kneed", speed_kmh=a[0], step_length=a[1], slope_deg=a[2], method=config.method,
                              nodes=config.nodes, knee_sequence=SEQUENCE)
        neighbour = dataclasses.replace(request, speed_kmh=b[0], step_length=b[1], slope_deg=b[2])
        _, solver = cached_solver(request, request.intervals, SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS)))
        at_a = solver.solve(w, nlp_parameters(request))
        duals = (at_a.lam_g, at_a.lam_x)
        again = solver.solve(at_a.w, nlp_parameters(request), duals=duals)
        plain = solver.solve(at_a.w, nlp_parameters(neighbour))
        with_duals = solver.solve(at_a.w, nlp_parameters(neighbour), duals=duals)
        out.append(dict(a=a, b=b, a_from_stored_iterate=_record(at_a), a_from_its_optimum_with_multipliers=_record(again),
                        b_from_iterate=_record(plain), b_with_multipliers=_record(with_duals)))
        print(f"{a} -> {b}: B from the iterate {plain.iterations} iterations (cost {plain.cost:.6g}), with the "
              f"multipliers {with_duals.iterations} (cost {with_duals.cost:.6g})", file=sys.stderr)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_warm", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--table", type=Path, default=Path("results/gaits/kneed/table.csv"),
                   help="KW table holding A's stored optimum (default: the committed one)")
    p.add_argument("--out", type=Path, default=Path("results/bench/gaits_warm.json"), help="output JSON")
    args = p.parse_args(argv)
    if not args.table.is_file():
        print(f"error: no such table {args.table}", file=sys.stderr)
        return 2
    pairs = compare(args.table)
    with atomic_path(args.out) as tmp:
        Path(tmp).write_text(json.dumps(dict(command="python -m bench.gaits_warm " + " ".join(argv or sys.argv[1:]),
                                             pairs=pairs), indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
