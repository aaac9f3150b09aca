"""Gait tables over speed x step length (x slope): ``python -m problems.gait_table --model kneed``.

Anthropomorphic Walker: 2-7 km/h x 0.5-1.2 m (11 x 15) on level ground, the cyclic gait
and its (kappa, iota) at each point (thesis Fig. 3.3, 3.4). Kneed Walker: 3-7 km/h x
0.5-1.0 m x -4.3..4.3 degrees (9 x 6 x 5), the efficient gait at each point (thesis
§4.1.3, Fig. 4.2). Points are solved by continuation (warm starts from solved
neighbours) in parallel processes or on a Dask cluster; the CSV is appended as points
finish, so an interrupted run resumes and computes only the missing points. Infeasible
points are kept with their status. Then the report is written: LaTeX table, figures,
fits (:mod:`problems.gaits.report`). One point is solved by :mod:`problems.gaits.table_points`.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path
from types import MappingProxyType
from typing import Sequence

import numpy as np

from ocp.grid import Grid
from ocp.sweep import run_sweep
from ocp.sweep_store import SweepStore
from ocp.transcription import METHODS
from problems.common.cli import Parser, fail, output_dir_problem
from problems.gaits.report import write_report
from problems.gaits.table_points import TableConfig, solve_point, table_fields
from problems.gaits.walkers import AUTO, KNEE_SEQUENCES, MODELS, walker_task

SEED = MappingProxyType({"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0})
"""The point the continuation starts from (the nearest grid point to it)."""


def axis_values(spec: str | tuple[float, float, int]) -> tuple[float, ...]:
    """'a:b:n' or (a, b, n) -> n evenly spaced values from a to b."""
    if isinstance(spec, str):
        parts = spec.split(":")
        if len(parts) != 3:
            raise ValueError(f"an axis is START:STOP:COUNT, got {spec!r}")
        spec = (float(parts[0]), float(parts[1]), int(parts[2]))
    start, stop, count = spec
    if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"bad axis {spec}: need finite ends and COUNT >= 1")
    if count == 1:
        if start != stop:
            raise ValueError(f"an axis with one value needs START == STOP, got {spec}")
        return (float(start),)
    return tuple(float(v) for v in np.round(np.linspace(start, stop, count), 10))


def parser() -> Parser:
    p = Parser(prog="python -m problems.gait_table", description=__doc__.split("\n\n")[1],
               epilog="example: python -m problems.gait_table --model anthropomorphic --out results/gaits/anthropomorphic")
    p.add_argument("--model", choices=MODELS, required=True)
    p.add_argument("--out", type=Path, help="output directory (default results/gaits/MODEL)")
    p.add_argument("--speeds", help="km/h as START:STOP:COUNT (default: the thesis range)")
    p.add_argument("--step-lengths", help="m as START:STOP:COUNT")
    p.add_argument("--slopes", help="degrees as START:STOP:COUNT (AW default 0:0:1)")
    p.add_argument("--method", choices=sorted(METHODS), default="hermite-simpson")
    p.add_argument("--nodes", type=int, default=0, help="collocation intervals (default: 80 AW, 90 KW)")
    p.add_argument("--knee-sequence", choices=sorted(KNEE_SEQUENCES) + [AUTO], default=AUTO,
                   help="KW knee-limit modes over a step; auto (default) solves each of the candidate "
                        "sequences and keeps the cheapest gait that re-simulates")
    p.add_argument("--max-iter", type=int, default=300,
                   help="IPOPT iterations per warm-started point (bounds the time a hopeless point takes)")
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: local processes)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="solve only; skip the LaTeX table and figures")
    p.add_argument("--report-only", action="store_true",
                   help="write the report from the points already in DIR/table.csv, solving nothing")
    p.add_argument("--no-figure-gaits", action="store_true", help="KW report without re-solving the Fig. 4.2 gaits")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    walker = walker_task(args.model)
    defaults = walker.table_axes
    try:
        axes = {
            "speed_kmh": axis_values(args.speeds or defaults["speed_kmh"]),
            "step_length_m": axis_values(args.step_lengths or defaults["step_length_m"]),
            "slope_deg": axis_values(args.slopes or defaults["slope_deg"]),
        }
        if min(axes["speed_kmh"]) <= 0 or min(axes["step_length_m"]) <= 0:
            raise ValueError("speeds and step lengths must be positive")
        if max(abs(s) for s in axes["slope_deg"]) >= 45:
            raise ValueError("slopes must be within +-45 degrees")
        if args.nodes and args.nodes < 2:
            raise ValueError(f"nodes must be >= 2, got {args.nodes}")
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"workers must be >= 1, got {args.workers}")
        grid = Grid(tuple((name, values) for name, values in axes.items()))
    except ValueError as exc:
        fail(str(exc))
    out = args.out or Path("results/gaits") / args.model
    if args.max_iter < 1:
        fail(f"--max-iter must be >= 1, got {args.max_iter}")
    if problem := output_dir_problem(out):
        fail(problem)
    out.mkdir(parents=True, exist_ok=True)
    config = TableConfig(args.model, args.method, args.nodes, args.knee_sequence, args.max_iter)
    try:
        store = SweepStore(out / "table.csv", grid, table_fields(walker))
    except ValueError as exc:
        fail(f"{out / 'table.csv'}: {exc} (use another --out, or delete the file to start over)")
    if args.report_only:
        if not store.done():
            fail(f"{out / 'table.csv'} has no points to report")
        write_report(out, walker, config, figure_gaits=not args.no_figure_gaits)
        return 0
    seed = grid.index({k: min(v, key=lambda x: abs(x - SEED[k])) for k, v in axes.items()})
    print(f"{args.model} gait table: {grid.size} points ({len(store.done())} already done) -> {out}", file=sys.stderr)
    try:
        summary = run_sweep(grid, functools.partial(solve_point, config), store, workers=args.workers,
                            seed_index=seed, progress=not args.no_progress, scheduler=args.scheduler)
    except RuntimeError as exc:
        fail(str(exc))
    print(f"solved {summary.solved}, failed {summary.failed}, skipped {summary.skipped} "
          f"in {summary.wall_seconds:.1f} s ({summary.points_per_second:.3f} points/s)")
    if not args.no_report:
        write_report(out, walker, config, figure_gaits=not args.no_figure_gaits)
    return 0


if __name__ == "__main__":
    sys.exit(main())
