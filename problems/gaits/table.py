"""Gait tables over speed x step length (x slope): ``python -m problems.gait_table --model kneed``.

Anthropomorphic Walker: 2-7 km/h x 0.5-1.2 m (11 x 15) on level ground, the cyclic gait
and its (kappa, iota) at each point (thesis Fig. 3.3, 3.4). Kneed Walker: 3-7 km/h x
0.5-1.0 m x -4.3..4.3 degrees (9 x 6 x 5), the efficient gait at each point (thesis
§4.1.3, Fig. 4.2). Points are solved by continuation (warm starts from solved
neighbours) in parallel processes or on a Dask cluster; the CSV is appended as points
finish, so an interrupted run resumes and computes only the missing points. Every row
records how it was computed (method, intervals, knee-sequence setting, iteration cap,
tolerances, package version, control bounds, the git commit of the gait code and the
point policy); a resume with other settings or another code version is refused.
Infeasible points are kept with their status. Then the report is written: LaTeX table, figures,
fits (:mod:`problems.gaits.report`); ``--report-only`` rebuilds it from table.csv without
solving. One point is solved by :mod:`problems.gaits.table_points`.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import functools
import io
import math
import os
import shlex
import sys
import time
from importlib import metadata
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import numpy as np

from ocp.grid import Grid
from ocp.solve import SolverOptions
from ocp.sweep import SweepSummary, run_sweep
from ocp.sweep_store import SweepStore, load_payload, payload_name
from ocp.transcription import METHODS
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail, output_dir_problem
from problems.gaits.judge import RESIM_TOL, TARGET_RTOL
from problems.gaits.report import LATEX_COLUMNS, write_report
from problems.gaits.table_points import (MAX_POINT_S, POINT_POLICY, TableConfig, control_fields, solve_point,
                                         table_fields)
from problems.gaits.table_complete import EvidenceRetry, choose_complete
from problems.gaits.table_schedule import NEAR_FAILURE_S, choose, run_table
from problems.gaits.table_version import gait_code_version
from problems.gaits.walkers import KNEE_SEQUENCES, KNEE_SETTINGS, MODELS, walker_task

SEED = MappingProxyType({"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0})
"""The point the continuation starts from (the nearest grid point to it)."""

INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT), as a shell reports it."""

RUNS_COLUMNS = ("started_utc", "wall_time_s", "computed", "solved", "failed", "interrupted", "workers",
               "load_start", "load_end", "command")
"""``DIR/runs.csv``: one row per table command that solved points (whole-command wall time,
workers, the machine's 1-minute load average at its start and end: the wall time of one
point depends on what else runs). An older file without the workers/load columns is
rewritten with them empty."""

SOLVE_OPTIONS = ("speeds", "step_lengths", "slopes", "method", "nodes", "knee_sequence", "max_iter", "max_point_s",
                 "workers", "scheduler", "no_progress", "no_report", "retry_failed", "warm_table", "complete",
                 "evidence_retry")
"""Options that only matter when points are solved (an error with ``--report-only``)."""


def axis_values(spec: str | tuple[float, float, int]) -> tuple[float, ...]:
    """'a:b:n' or (a, b, n) -> n evenly spaced values from a to b."""
    if isinstance(spec, str):
        parts = spec.split(":")
        if len(parts) != 3:
            raise ValueError(f"an axis is START:STOP:COUNT, got {spec!r}")
        try:
            spec = (float(parts[0]), float(parts[1]), int(parts[2]))
        except ValueError:
            raise ValueError(f"an axis is START:STOP:COUNT with numbers, got {spec!r}") from None
    start, stop, count = spec
    if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"bad axis {spec}: need finite ends and COUNT >= 1")
    if count == 1:
        if start != stop:
            raise ValueError(f"an axis with one value needs START == STOP, got {spec}")
        return (float(start),)
    return tuple(float(v) for v in np.round(np.linspace(start, stop, count), 10))


def table_settings(config: TableConfig) -> dict[str, Any]:
    """How every point of the table is computed; recorded in each CSV row and compared on
    resume (``ocp.sweep_store.SweepStore``'s settings): also the gait code's git commit
    (``table_version.gait_code_version``) and ``table_points.POINT_POLICY``, so that a
    resume at another code version is refused instead of mixing versions in one table."""
    walker = config.walker
    options = SolverOptions(max_iter=config.max_iter)
    try:
        version = metadata.version("physmotion")
    except metadata.PackageNotFoundError:
        version = "unknown"
    return {"method": config.method, "intervals": config.nodes or walker.default_intervals,
            "knee_sequence_setting": config.knee_sequence if walker.has_knees else "none",
            "max_iter": config.max_iter, "max_point_s": config.max_point_s, "ipopt_tol": options.tol, "ipopt_constraint_tol": options.constraint_tol,
            "resim_tol": RESIM_TOL, "target_rtol": TARGET_RTOL, "package_version": version,
            "control_bounds": bounds_text(walker.control_bounds),
            "gait_code": gait_code_version(), "point_policy": POINT_POLICY}


def earlier_optima(directory: Path, grid: Grid, out: Path) -> dict:
    """Grid index -> stored payload of each solved point of the table in ``directory``
    (``--warm-table``); raises ValueError for a missing table or the output directory itself."""
    if not (directory / "table.csv").is_file():
        raise ValueError(f"--warm-table: {directory / 'table.csv'} does not exist")
    if directory.resolve() == Path(out).resolve():
        raise ValueError("--warm-table must be another directory than --out")
    with open(directory / "table.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("status") == "solved"]
    found = {}
    for r in rows:
        try:
            idx = grid.index({n: float(r[n]) for n in grid.names})
        except (KeyError, ValueError):
            continue                                # not a point of this grid
        path = directory / "table.warm" / payload_name(grid.point(idx))
        if path.exists():
            found[idx] = load_payload(path)
    return found


def bounds_text(bounds: Mapping[str, tuple[float, float]]) -> str:
    """The control bounds as one settings cell, e.g. 'kK1=0.0:100.0 dK1=0.0:10.0' (exact
    floats): a table computed under other bounds (say, relaxed spring bounds) is refused."""
    return " ".join(f"{name}={float(lo)!r}:{float(hi)!r}" for name, (lo, hi) in bounds.items())


def solve_budgeted(config: TableConfig, budget_s: float, point: dict, warm, progress: str | None = None):
    """``solve_point`` with the point's wall-time budget set by the scheduler
    (:mod:`problems.gaits.table_schedule`: cut next to failed points) and its journal."""
    return solve_point(dataclasses.replace(config, max_point_s=budget_s), point, warm, progress)


def parser() -> Parser:
    p = Parser(prog="python -m problems.gait_table", description=__doc__.split("\n\n")[1],
               epilog="example: python -m problems.gait_table --model anthropomorphic --out results/gaits/anthropomorphic")
    p.add_argument("--model", choices=MODELS, required=True, help="walker model")
    p.add_argument("--out", type=Path, help="output directory (default results/gaits/MODEL)")
    p.add_argument("--speeds", help="speeds in km/h as START:STOP:COUNT (default: the thesis range)")
    p.add_argument("--step-lengths", help="step lengths in m as START:STOP:COUNT")
    p.add_argument("--slopes", help="slopes in degrees (positive uphill) as START:STOP:COUNT (AW default 0:0:1)")
    p.add_argument("--method", choices=sorted(METHODS), help="collocation method (default: the walker's, hermite-simpson AW, radau5 KW)")
    p.add_argument("--nodes", type=int, help="collocation intervals per step (default: 80 AW, 54 KW)")
    p.add_argument("--knee-sequence", choices=sorted(KNEE_SEQUENCES) + list(KNEE_SETTINGS),
                   help="Kneed Walker only: knee-limit modes over a step (default: the walker's, thesis: the "
                        "thesis's family, strike-release where it is solved, else bent-contact, a heel strike on "
                        "a bent knee); auto solves each of free and strike-release and keeps the cheapest gait "
                        "that re-simulates; a single name solves only that sequence")
    p.add_argument("--max-iter", type=int,
                   help="IPOPT iterations per warm-started point (default 300; bounds the time a hopeless point takes)")
    p.add_argument("--max-point-s", type=float,
                   help=f"wall-time budget of one point in s (default {MAX_POINT_S:g}): every IPOPT solve of the "
                        "point is capped at what is left of it")
    p.add_argument("--retry-failed", action="store_true",
                   help="retry every failed point once from its nearest solved neighbour, also one it was started "
                        "from before (after a code fix); without it a failed point is retried only from a newly "
                        f"solved neighbour, with a {NEAR_FAILURE_S:g}-s budget")
    p.add_argument("--warm-table", type=Path,
                   help="directory of an earlier table of this walker (its table.csv and table.warm/), e.g. one "
                        "computed by older code: each point it solved is started first from its optimum there "
                        "(a recomputation; --out must be another directory)")
    p.add_argument("--complete", action="store_true",
                   help="finish the table: solve only points without a row (no retries), a point with no solved "
                        "grid neighbour warm from the nearest solved point (problems.gaits.table_complete)")
    p.add_argument("--evidence-retry", action="store_true",
                   help="re-run once, with the worker's journal, each failed row whose search was ended by the hard "
                        "limit before any candidate's result was noted (nothing else is solved)")
    p.add_argument("--workers", type=int, help="processes (default: all cores)")
    p.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (default: local processes)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true", help="solve only; skip the LaTeX table and figures")
    p.add_argument("--report-only", action="store_true",
                   help="rebuild table.tex, the figures and summary.json from DIR/table.csv and its stored "
                        "optima, solving nothing (e.g. after another machine finished the table)")
    p.add_argument("--columns", help="comma-separated table.tex columns (default: the walker's; choose from "
                                     f"{', '.join(LATEX_COLUMNS)} and control_NAME)")
    return p


def _check_options(args) -> None:
    """Contradictory or meaningless combinations are bad input (exit 2, nothing written)."""
    walker = walker_task(args.model)
    if args.report_only:
        given = [o for o in SOLVE_OPTIONS if getattr(args, o) not in (None, False)]
        if given:
            fail(f"--report-only solves nothing; drop --{given[0].replace('_', '-')}")
    modes = [o for o in ("complete", "evidence_retry", "retry_failed", "warm_table", "scheduler")
             if getattr(args, o) not in (None, False)]
    if len(modes) > 1 and set(modes) & {"complete", "evidence_retry"}:
        fail(f"--{modes[0].replace('_', '-')} and --{modes[1].replace('_', '-')} contradict each other")
    if args.knee_sequence is not None and not walker.has_knees:
        fail(f"--knee-sequence applies to a walker with knees, not {args.model}")
    if args.max_iter is not None and args.max_iter < 1:
        fail(f"--max-iter must be >= 1, got {args.max_iter}")
    if args.max_point_s is not None and not (math.isfinite(args.max_point_s) and args.max_point_s > 0):
        fail(f"--max-point-s must be a positive number of seconds, got {args.max_point_s}")
    if args.nodes is not None and args.nodes < 2:
        fail(f"nodes must be >= 2, got {args.nodes}")
    if args.workers is not None and args.workers < 1:
        fail(f"workers must be >= 1, got {args.workers}")


def _grid(args, walker) -> Grid:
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
        return Grid(tuple((name, values) for name, values in axes.items()))
    except ValueError as exc:
        fail(str(exc))


def _columns(args, walker) -> tuple[str, ...] | None:
    if args.columns is None:
        return None
    columns = tuple(c.strip() for c in args.columns.split(",") if c.strip())
    unknown = [c for c in columns if c not in LATEX_COLUMNS and c not in control_fields(walker)]
    if not columns or unknown:
        fail(f"--columns: unknown column(s) {unknown or '(none given)'}; choose from "
             f"{', '.join(LATEX_COLUMNS)} and control_NAME")
    return columns


def _log_run(path: Path, started: datetime.datetime, wall: float, summary, argv: Sequence[str], workers: int,
             load: tuple[float, ...]) -> None:
    """Append this command's row to runs.csv (fsync'ed, header on creation; a last line cut
    by a kill is dropped first)."""
    if path.exists() and path.stat().st_size:
        data = path.read_bytes()
        if not data.endswith(b"\n"):             # a line cut by a kill mid-append: drop it
            with open(path, "r+b") as fh:
                fh.truncate(data.rfind(b"\n") + 1)
        with open(path, newline="", encoding="utf-8") as fh:
            old = list(csv.DictReader(fh))
        if old and tuple(old[0]) != RUNS_COLUMNS:   # older columns: rewrite with the new ones
            rewritten = io.StringIO()
            writer = csv.DictWriter(rewritten, RUNS_COLUMNS, lineterminator="\n", restval="", extrasaction="ignore")
            writer.writeheader()
            writer.writerows(old)
            with atomic_path(path) as tmp:
                tmp.write_text(rewritten.getvalue(), encoding="utf-8")
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    if not path.exists() or path.stat().st_size == 0:
        writer.writerow(RUNS_COLUMNS)
    writer.writerow([started.isoformat(timespec="seconds"), f"{wall:.3f}", summary.computed, summary.solved,
                     summary.failed, summary.interrupted, workers, f"{load[0]:.1f}", f"{os.getloadavg()[0]:.1f}",
                     shlex.join(["python", "-m", "problems.gait_table", *argv])])
    with open(path, "a", encoding="utf-8", newline="") as fh:
        fh.write(buf.getvalue())
        fh.flush()
        os.fsync(fh.fileno())


def main(argv: Sequence[str] | None = None) -> int:
    start = time.perf_counter()
    started = datetime.datetime.now(datetime.timezone.utc)
    load = os.getloadavg()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser().parse_args(argv)
    _check_options(args)
    walker = walker_task(args.model)
    columns = _columns(args, walker)
    out = args.out or Path("results/gaits") / args.model
    if problem := output_dir_problem(out):
        fail(problem)
    if args.report_only:
        if not (out / "table.csv").exists():
            fail(f"{out / 'table.csv'} does not exist: nothing to report")
        try:
            write_report(out, walker, columns=columns)
        except ValueError as exc:
            fail(f"{out / 'table.csv'}: {exc}")
        print(f"wrote the report of {out / 'table.csv'} ({time.perf_counter() - start:.1f} s)")
        return 0
    grid = _grid(args, walker)
    config = TableConfig(args.model, args.method or walker.default_method, args.nodes or 0,
                         args.knee_sequence or walker.default_knee_sequence, args.max_iter or 300,
                         args.max_point_s or MAX_POINT_S)
    try:
        prior = earlier_optima(args.warm_table, grid, out) if args.warm_table is not None else None
    except ValueError as exc:
        fail(str(exc))
    out.mkdir(parents=True, exist_ok=True)
    try:
        store = SweepStore(out / "table.csv", grid, table_fields(walker), settings=table_settings(config))
    except ValueError as exc:
        fail(f"{exc} (rerun with the table's settings, use another --out, or delete the file to start over)")
    workers = args.workers or os.cpu_count() or 1
    done_before = store.done()
    solved_before = sum(store.has_payload(i) for i in done_before)
    seed = grid.index({k: min(v, key=lambda x: abs(x - SEED[k])) for k, v in grid.axes})
    print(f"{args.model} gait table: {grid.size} points ({len(store.done())} already done) -> {out}", file=sys.stderr)
    try:
        if args.scheduler is not None:
            summary = run_sweep(grid, functools.partial(solve_point, config), store, workers=args.workers,
                                seed_index=seed, progress=not args.no_progress, scheduler=args.scheduler)
        else:
            chooser = (choose_complete if args.complete else EvidenceRetry(store.rows()) if args.evidence_retry
                       else choose)
            summary = run_table(grid, functools.partial(solve_budgeted, config), store, seed, config.max_point_s,
                                workers=workers, retry_all=args.retry_failed, prior=prior, journal=True,
                                chooser=chooser)
    except RuntimeError as exc:
        fail(str(exc))
    except KeyboardInterrupt:                     # a second Ctrl-C: the points in flight are abandoned
        after = SweepStore(out / "table.csv", grid, table_fields(walker), settings=table_settings(config))
        solved = sum(after.has_payload(i) for i in after.done()) - solved_before
        computed = len(after.done()) - len(done_before)
        _log_run(out / "runs.csv", started, time.perf_counter() - start,
                 SweepSummary(grid.size, len(done_before), solved, computed - solved, 0.0, True), argv, workers, load)
        print(f"interrupted: {len(after.done())} of {grid.size} points are in {out / 'table.csv'}; "
              "the same command resumes", file=sys.stderr)
        return INTERRUPTED
    wall = time.perf_counter() - start
    if summary.computed:
        _log_run(out / "runs.csv", started, wall, summary, argv, workers, load)
    print(f"solved {summary.solved}, failed {summary.failed}, skipped {summary.skipped} "
          f"in {wall:.1f} s ({summary.points_per_second:.3f} points/s)")
    if summary.interrupted:
        print(f"interrupted: {len(store.done())} of {grid.size} points are in {out / 'table.csv'}; "
              "the same command resumes", file=sys.stderr)
        return INTERRUPTED
    if not args.no_report:
        write_report(out, walker, columns=columns)
    return 0


if __name__ == "__main__":
    sys.exit(main())
