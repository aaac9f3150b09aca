"""The Kneed Walker table's grazing failures re-run with the knee-limit margin (and one
point it solved, as a control).

Points of the main KW table (strike-release, Radau-5 54) that converged but whose
transcription re-simulated with an error of 1e-4 to 4e-3 because the optimum touched a
knee limit mid-phase (the exact flow took a knee strike there), each re-solved as the table
solves it: warm from the stored strike-release optimum of the neighbour it was started
from, with the continuation path, no cold fallback and no mesh refinement, then judged.
``--before-table``: a table.csv of the points' earlier run (e.g. the one committed at
c27d9c1) whose rows are reported beside.

``python -m bench.gaits_grazing [--table results/gaits/kneed/table.csv] [--before-table OLD]``
writes ``results/bench/gaits_grazing.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ocp.solve import SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits.judge import judge
from problems.gaits.request import GaitRequest
from problems.gaits.stored import read_table, stored_iterates, table_config
from problems.gaits.strategy import search

SEQUENCE = "strike-release"
PAIRS = (((5.0, 0.8, 0.0), (5.0, 0.7, 0.0)), ((4.5, 0.7, -4.3), (4.5, 0.7, -2.15)),
         ((5.5, 0.8, -2.15), (5.5, 0.8, 0.0)), ((5.0, 0.7, 2.15), (5.0, 0.7, 0.0)),
         ((3.5, 0.8, 0.0), (3.5, 0.7, 0.0)))
"""(point, the neighbour the table warm-started it from), (km/h, m, deg): four grazing
failures, then a point the table solved (a control: it must stay solved)."""
AXES = ("speed_kmh", "step_length_m", "slope_deg")


def _row(table, point) -> int | None:
    hits = [k for k in range(len(table["status"]))
            if all(math.isclose(float(table[a][k]), v, abs_tol=1e-9) for a, v in zip(AXES, point))]
    return hits[0] if hits else None


def rerun(table_path: Path, before_path: Path | None) -> list[dict]:
    table = read_table(table_path)
    before = read_table(before_path) if before_path is not None else None
    records = []
    for point, neighbour in PAIRS:
        k = _row(table, neighbour)
        config = table_config(table, "kneed", k or 0)
        iterates = stored_iterates(table_path.with_suffix(".warm"), table, k, config) if k is not None else {}
        record = dict(point=point, neighbour=neighbour)
        if SEQUENCE not in iterates:
            records.append({**record, "status": "not run: no stored strike-release optimum of the neighbour"})
            continue
        request = GaitRequest(model="kneed", speed_kmh=point[0], step_length=point[1], slope_deg=point[2],
                              method=config.method, nodes=config.nodes, knee_sequence=SEQUENCE)
        start_request = dataclasses.replace(request, speed_kmh=neighbour[0], step_length=neighbour[1],
                                            slope_deg=neighbour[2])
        start = time.perf_counter()
        found = search(request, iterates[SEQUENCE], start_request, SolverOptions(max_iter=300), cold_fallback=False,
                       refinements=0)
        gait = judge(*found)
        record.update(status=gait.status, reason=gait.reason, cost=gait.solution.cost,
                      iterations=gait.solution.iterations, transcription_error=gait.transcription_error,
                      resim_error=gait.resim_error, seconds=time.perf_counter() - start)
        b = _row(before, point) if before is not None else None
        if b is not None:
            record["before"] = {n: before[n][b].item() if isinstance(before[n][b], np.generic) else before[n][b]
                                for n in ("status", "cost", "transcription_error", "reason")}
        print(f"{point}: {record['status']}, transcription error {record['transcription_error']:.2e}"
              + (f" (before: {record['before']['status']}, {record['before']['transcription_error']:.2e})"
                 if "before" in record else ""), file=sys.stderr)
        records.append(record)
    return records


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_grazing", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--table", type=Path, default=Path("results/gaits/kneed/table.csv"),
                   help="the KW table whose stored neighbour optima start the points (default: the committed one)")
    p.add_argument("--before-table", type=Path, help="a table.csv of an earlier run of these points, reported beside")
    p.add_argument("--out", type=Path, default=Path("results/bench/gaits_grazing.json"), help="output JSON")
    args = p.parse_args(argv)
    for path in (args.table, args.before_table):
        if path is not None and not path.is_file():
            print(f"error: no such table {path}", file=sys.stderr)
            return 2
    records = rerun(args.table, args.before_table)
    with atomic_path(args.out) as tmp:
        Path(tmp).write_text(json.dumps(dict(command="python -m bench.gaits_grazing " + " ".join(argv or sys.argv[1:]),
                                             points=records), indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
