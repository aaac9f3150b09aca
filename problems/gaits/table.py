"""Gait tables over speed x step length (x slope): ``python -m problems.gait_table --model kneed``.

Anthropomorphic Walker: 2-7 km/h x 0.5-1.2 m (11 x 15) on level ground, the cyclic gait
and its (kappa, iota) at each point (thesis Fig. 3.3, 3.4). Kneed Walker: 3-7 km/h x
0.5-1.0 m x -4.3..4.3 degrees (9 x 6 x 5), the efficient gait at each point (thesis
§4.1.3, Fig. 4.2). Points are solved by continuation (warm starts from solved
neighbours) in parallel processes or on a Dask cluster; the CSV is appended as points
finish, so an interrupted run resumes and computes only the missing points. Infeasible
points are kept with their status. Then the report is written: LaTeX table, figures,
fits (problems.gait_report).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ocp.sweep import Grid, SweepStore, run_sweep
from ocp.transcription import METHODS
from ocp.solve import Solution, SolverOptions
from problems.common.cli import Parser, fail
from problems.gaits.search import (AUTO, KNEE_SEQUENCES, MODELS, Gait, GaitRequest, best_gait, candidate_requests,
                                  judge, search)

DEFAULT_AXES = {
    "anthropomorphic": {"speed_kmh": (2.0, 7.0, 11), "step_length_m": (0.5, 1.2, 15), "slope_deg": (0.0, 0.0, 1)},
    "kneed": {"speed_kmh": (3.0, 7.0, 9), "step_length_m": (0.5, 1.0, 6), "slope_deg": (-4.3, 4.3, 5)},
}
SEED = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}
FIELDS = ("status", "reason", "cost", "iterations", "solve_s", "resim_error", "transcription_error",
          "max_floquet", "stable",
          "period_s", "speed_resim_kmh", "step_resim_m", "pre_impact_dphi_stance", "pre_impact_dphi_swing",
          "knee_at_contact_deg", "torso_lean_deg")
KNEE_FIELDS = ("knee_sequence", "candidates")


@dataclass(frozen=True)
class TableConfig:
    """Everything a worker needs to solve one point (picklable)."""

    model: str
    method: str
    nodes: int
    knee_sequence: str
    max_iter: int = 300


def point_request(config: TableConfig, point: dict) -> GaitRequest:
    return GaitRequest(model=config.model, slope_deg=point["slope_deg"], speed_kmh=point["speed_kmh"],
                       step_length=point["step_length_m"], method=config.method, nodes=config.nodes,
                       knee_sequence=config.knee_sequence)


def table_fields(model_name: str) -> tuple[str, ...]:
    """The CSV columns of a table for ``model_name``."""
    return FIELDS + (KNEE_FIELDS if model_name == "kneed" else ()) + control_fields(model_name)


def gait_row(gait: Gait, model) -> dict:
    """One CSV row: verdict, solver statistics, controls and the quantities the report uses."""
    x_end = gait.states[-1]
    n_q = model.n_q
    row = {
        "status": gait.status, "reason": gait.reason, "cost": gait.solution.cost,
        "iterations": gait.solution.iterations, "solve_s": gait.solution.wall_time,
        "resim_error": gait.resim_error, "transcription_error": gait.transcription_error,
        "max_floquet": float(np.max(np.abs(gait.floquet))) if gait.floquet.size else math.nan,
        "stable": gait.stable, "period_s": gait.period, "speed_resim_kmh": gait.resim_speed * 3.6,
        "step_resim_m": gait.resim_step_length,
        # pre-collision velocities of the two legs (Fig. 3.4), from the state before heel strike
        "pre_impact_dphi_stance": x_end[n_q] if gait.request.model == "anthropomorphic" else x_end[n_q + 1],
        "pre_impact_dphi_swing": x_end[n_q + 1] if gait.request.model == "anthropomorphic" else x_end[n_q + 3],
        "knee_at_contact_deg": math.degrees(x_end[3] - x_end[4]) if gait.request.model == "kneed" else math.nan,
        "torso_lean_deg": (-(math.degrees(float(np.mean(gait.states[:, 0]))) + gait.request.slope_deg)
                           if gait.request.model == "kneed" else math.nan),
    }
    row.update({f"control_{k}": v for k, v in gait.controls.items()})
    return row


AXES = ("speed_kmh", "step_length_m", "slope_deg")


def pack_payload(point: dict, solutions: Sequence[Solution | None]) -> np.ndarray:
    """The point's axis values, then per candidate search its last NLP iterate (converged
    or not: still the best start a neighbour has for that knee sequence; empty if it was
    not tried) prefixed by its length: a neighbour continues each knee sequence from
    exactly its own iterate."""
    blocks = [np.array([point[a] for a in AXES] + [len(solutions)], dtype=float)]
    for solution in solutions:
        w = np.zeros(0) if solution is None else solution.w
        blocks.append(np.concatenate([[w.size], w]))
    return np.concatenate(blocks)


def unpack_payload(payload: np.ndarray) -> tuple[dict, list[np.ndarray | None]]:
    """Inverse of ``pack_payload``: (axis values, iterate per candidate or None)."""
    point = dict(zip(AXES, payload[:3]))
    iterates, at = [], 4
    for _ in range(int(payload[3])):
        size = int(payload[at])
        w = payload[at + 1:at + 1 + size]
        iterates.append(w if w.size and np.all(np.isfinite(w)) else None)
        at += 1 + size
    return point, iterates


def search_point(config: TableConfig, point: dict, warm: np.ndarray | None) -> tuple[Gait, list]:
    """Every candidate knee sequence of the configuration at ``point`` (one unless
    'auto'), each warm-started from the iterate of the same sequence in the neighbour's
    payload ``warm``; cold only without a neighbour (a cold Kneed Walker search on a slope
    takes minutes), and after the first converged candidate without the continuation path
    (one direct warm solve each). The converged candidates are then judged (re-simulated) cheapest
    first until one is solved: a costlier one cannot be the best gait. Returns (best gait,
    per candidate its ``Gait`` if judged, its ``Solution`` if only solved, None if not
    tried)."""
    request = point_request(config, point)
    warm_point, iterates = unpack_payload(warm) if warm is not None else (None, [])
    found = []
    for k, candidate in enumerate(candidate_requests(request)):
        w = iterates[k] if k < len(iterates) else None
        if w is None and warm is not None:
            found.append(None)  # the neighbour has no iterate of this sequence
            continue
        # once a candidate has converged, the others get one direct warm solve (no
        # continuation path from the neighbour): that bounds what a losing sequence costs
        converged = any(f is not None and f[3].success for f in found)
        warm_request = None if w is None or converged else dataclasses.replace(
            point_request(config, warm_point), knee_sequence=candidate.knee_sequence)
        # a failed warm start is recorded as failed rather than retried cold: that keeps a
        # table's run time bounded (the single-gait CLI does retry cold)
        options = SolverOptions(max_iter=config.max_iter if w is not None else 1000)
        found.append((candidate, *search(candidate, w, warm_request, options, cold_fallback=w is None)))
    order = sorted((i for i, f in enumerate(found) if f is not None),
                   key=lambda i: (not found[i][3].success, found[i][3].cost))
    results: list = [None if f is None else f[3] for f in found]
    judged = []
    for i in order:
        results[i] = judge(*found[i])
        judged.append(results[i])
        if results[i].status == "solved":
            break
    return best_gait(judged), results


def _candidate_text(candidate: GaitRequest, result) -> str:
    if result is None:
        return f"{candidate.knee_sequence}:not-tried"
    if isinstance(result, Gait):
        return f"{candidate.knee_sequence}:{result.status}:{result.solution.cost:.6g}"
    return f"{candidate.knee_sequence}:not-judged:{result.cost:.6g}"


def solve_point(config: TableConfig, point: dict, warm: np.ndarray | None):
    """Top-level worker: solve one grid point (``search_point``); the row reports the
    best gait and lists every candidate as sequence:status:cost."""
    gait, results = search_point(config, point, warm)
    request = point_request(config, point)
    row = gait_row(gait, request.build_model())
    if config.model == "kneed":
        row["knee_sequence"] = gait.request.knee_sequence
        row["candidates"] = " ".join(_candidate_text(c, r) for c, r in zip(candidate_requests(request), results))
    solutions = [None if r is None else (r.solution if isinstance(r, Gait) else r) for r in results]
    payload = pack_payload(point, solutions) if gait.status == "solved" else None
    return row, payload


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


def control_fields(model_name: str) -> tuple[str, ...]:
    model = GaitRequest(model=model_name).build_model()
    return tuple(f"control_{c}" for c in model.control_names)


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
    defaults = DEFAULT_AXES[args.model]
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
    out.mkdir(parents=True, exist_ok=True)
    if args.max_iter < 1:
        fail(f"--max-iter must be >= 1, got {args.max_iter}")
    config = TableConfig(args.model, args.method, args.nodes, args.knee_sequence, args.max_iter)
    try:
        store = SweepStore(out / "table.csv", grid, table_fields(args.model))
    except ValueError as exc:
        fail(f"{out / 'table.csv'}: {exc} (use another --out, or delete the file to start over)")
    if args.report_only:
        from problems.gaits.report import write_report

        if not store.done():
            fail(f"{out / 'table.csv'} has no points to report")
        write_report(out, args.model, config, figure_gaits=not args.no_figure_gaits)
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
        from problems.gaits.report import write_report

        write_report(out, args.model, config, figure_gaits=not args.no_figure_gaits)
    return 0


if __name__ == "__main__":
    sys.exit(main())
