"""MUMPS fill-reducing ordering vs IPOPT's CPU time per iteration on KW table warm solves
(issue 16 item 3: IPOPT's time is mostly the KKT factorisations, ``bench.gaits_failures``).

Per point (strike-release, Radau-5, 54 intervals, warm from the earlier table's optimum at
the point, ``bench.gaits_failures.EARLIER``, as the table started it), one solve per
ordering (IPOPT option ``mumps_pivot_order``: 0 AMD, 2 AMF, 4 PORD, 5 METIS, 6 QAMD,
default 7 = MUMPS's automatic choice) on the same NLP and derivatives; IPOPT's own timing
statistics give the CPU seconds of the whole algorithm and of the linear-system solves
(CPU, so robust to the machine's load). The orderings also change the pivots and so the
iterations and, sometimes, the local optimum reached.

``python -m bench.gaits_mumps_order --point 3.5,0.8,-2.15 --orders default,0,2,4,5,6``
adds rows to results/bench/gaits_mumps_order.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
import sys
import tempfile
from pathlib import Path

from bench.gaits_failures import earlier_payload
from ocp.solve import Solver, SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits import strategy
from problems.gaits.table_points import TableConfig, point_request, unpack_payload_sources

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "gaits_mumps_order.json"
ORDERS = ("default", "0", "2", "4", "5", "6")


def run(point: dict, orders: list[str]) -> list[dict]:
    request = dataclasses.replace(point_request(TableConfig("kneed", "radau5", 54, "thesis"), point),
                                  knee_sequence="strike-release")
    warm = earlier_payload(point)
    if warm is None:
        raise ValueError(f"the earlier table has no optimum at {point}")
    _, iterates = unpack_payload_sources(warm)
    options = SolverOptions(max_iter=strategy.WARM_MAX_ITER, extra=dict(strategy.WARM_OPTIONS))
    _, capped = strategy.cached_solver(request, request.intervals, options)
    rows = []
    for order in orders:
        with tempfile.TemporaryDirectory() as tmp:
            log = Path(tmp) / "ipopt.log"
            extra = {**strategy.WARM_OPTIONS, "print_timing_statistics": "yes", "output_file": str(log),
                     "file_print_level": 3, **({} if order == "default" else {"mumps_pivot_order": int(order)})}
            solver = Solver(capped.nlp, dataclasses.replace(options, extra=extra), derivatives=capped._derivatives)
            solution = solver.solve(iterates[0][1], strategy.nlp_parameters(request))
            text = log.read_text()
        cpu = float(re.search(r"OverallAlgorithm\.+:\s+([\d.]+)", text).group(1))
        linear = float(re.search(r"PDSystemSolverTotal\.+:\s+([\d.]+)", text).group(1))
        rows.append({"point": list(point.values()), "order": order, "status": solution.status,
                     "iterations": solution.iterations, "cost": solution.cost, "cpu_s": cpu, "linear_cpu_s": linear,
                     "cpu_ms_per_iteration": 1e3 * cpu / max(1, solution.iterations),
                     "linear_ms_per_iteration": 1e3 * linear / max(1, solution.iterations)})
        print(f"{order}: {solution.status}, {solution.iterations} its, {rows[-1]['cpu_ms_per_iteration']:.1f} ms/it "
              f"(linear {rows[-1]['linear_ms_per_iteration']:.1f}), cost {solution.cost:.8f}", file=sys.stderr)
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.gaits_mumps_order", description=__doc__.split("\n\n")[0])
    parser.add_argument("--point", action="append", default=[], metavar="KMH,M,DEG",
                        help="a KW table point (km/h, m, deg) the earlier table solved")
    parser.add_argument("--orders", default=",".join(ORDERS),
                        help=f"comma-separated mumps_pivot_order values or 'default' (default {','.join(ORDERS)})")
    args = parser.parse_args(argv)
    try:
        points = [dict(zip(("speed_kmh", "step_length_m", "slope_deg"), (float(v) for v in t.split(","))))
                  for t in args.point]
        orders = args.orders.split(",")
        if not points or any(len(p) != 3 for p in points) or any(o not in ORDERS for o in orders):
            raise ValueError(f"give --point KMH,M,DEG and --orders from {','.join(ORDERS)}")
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = json.loads(OUT.read_text()) if OUT.exists() else []
    for point in points:
        try:
            found = run(point, orders)
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        rows = [r for r in rows if r["point"] != list(point.values()) or r["order"] not in orders] + found
        with atomic_path(OUT) as tmp:
            tmp.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
