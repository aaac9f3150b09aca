"""Find a cyclic walking gait and write it out: ``python -m problems.cyclic_gaits --slope 4.3``.

Kneed Walker (default): the efficient periodic gait of thesis (4.9)-(4.10) for a slope,
speed and step length. Anthropomorphic Walker: the periodic gait and its controls
(kappa, iota) for a speed and step length, thesis (3.14). With every control fixed and
``--limit-cycle``, the limit cycle of either model (speed and step length free).

A request inside the range of the committed gait table (``results/gaits/MODEL/table.csv``,
or ``--table``) starts from the nearest solved point's stored optimum; otherwise, or if
that fails, from the walker's cold-start guess; if no knee sequence solves, from the
default gait (5 km/h, 0.7 m, level) continued to the request in small steps.
Writes DIR/gait.h5 (see :mod:`problems.gaits.gait_file`) and DIR/gait.png (and .pdf), a
failed gait too. Exit status: 0 solved, 1 failed (no convergence, or the re-simulation
does not reproduce the gait), 2 bad input (contradictory options included).
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ocp.transcription import METHODS
from problems.common.cli import FAILED, Parser, fail, name_values, output_dir_problem
from problems.gaits.candidates import candidate_requests, find_gait
from problems.gaits.dominated import DOMINATED_RATIO, dominated
from problems.gaits.gait_file import write_gait
from problems.gaits.judge import RESIM_TOL, Gait, best_gait
from problems.gaits.limit_cycles import cycle_line, find_all_cycles, find_limit_cycle
from problems.gaits.plots import plot_gait
from problems.gaits.request import GaitRequest
from problems.gaits.stored import candidates_at, nearest_start, table_mesh
from problems.gaits.strategy import SLOPE_STEP_DEG
from problems.gaits.walkers import AUTO, KNEE_SEQUENCES, KNEE_SETTINGS, MODELS, walker_task


DEFAULT_SPEED_KMH = 5.0
DEFAULT_STEP_LENGTH_M = 0.7
REPOSITORY = Path(__file__).resolve().parents[2]


def parser() -> Parser:
    p = Parser(
        prog="python -m problems.cyclic_gaits",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
        epilog="example: python -m problems.cyclic_gaits --model anthropomorphic --speed 4 --step-length 0.6 --out out/aw",
    )
    p.add_argument("--model", choices=MODELS, default="kneed", help="walker model (default: kneed)")
    p.add_argument("--slope", type=float, default=0.0, help="ground slope in degrees, positive uphill (default 0)")
    p.add_argument("--speed", type=float, help=f"target speed in km/h (default {DEFAULT_SPEED_KMH:g})")
    p.add_argument("--step-length", type=float, help=f"target step length in m (default {DEFAULT_STEP_LENGTH_M:g})")
    p.add_argument("--limit-cycle", action="store_true",
                   help="leave speed and step length free: the limit cycle of fully fixed controls")
    p.add_argument("--all-cycles", action="store_true",
                   help="with every control fixed (implies --limit-cycle): list every limit cycle found over "
                        "the period windows with its stability, and write DIR/cycle_K.h5 for each")
    p.add_argument("--kappa", type=float, help="fix the AW hip stiffness kappa (N m/rad per kg body mass)")
    p.add_argument("--iota", type=float, help="fix the toe-off impulse iota (N s per kg body mass; either model)")
    p.add_argument("--control", action="append", metavar="NAME=VALUE",
                   help="fix another control, e.g. kH=1.2 (repeatable; per kg body mass, rad)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="override a model parameter, e.g. foot_radius=0 (repeatable; SI units, rad; the slope is --slope)")
    p.add_argument("--method", choices=sorted(METHODS),
                   help="collocation method (default: the table's when it warm-starts the search, else the walker's)")
    p.add_argument("--nodes", type=int,
                   help="collocation intervals over the step (default: the table's when it warm-starts the search, "
                        "else the walker's)")
    p.add_argument("--knee-sequence", choices=sorted(KNEE_SEQUENCES) + list(KNEE_SETTINGS),
                   help="Kneed Walker only: knee-limit modes over the step: free (limits never reached), strike "
                        "(swing knee locks before contact), strike-release (and the stance knee releases for "
                        "push-off), bent-contact (heel strike on a bent knee that locks in early stance); settings: "
                        "thesis (the tables' default: strike-release, else bent-contact, the first that is solved); "
                        "default auto: solves free and strike-release and keeps the cheapest gait that re-simulates "
                        "(at a committed table's point, not rerunning one whose table optimum costs 1.5x another's)")
    p.add_argument("--touch", action="store_true",
                   help="Kneed Walker: re-solve a converged gait whose transcription fails the judge because the "
                        "exact flow strikes a knee limit mid-phase with a touch of that limit there "
                        "(problems.gaits.touch; off by default)")
    p.add_argument("--table", default="default",
                   help="gait table (table.csv) whose nearest solved point warm-starts the search when the request "
                        "lies inside its range with the same method and intervals (default: the repository's "
                        "results/gaits/MODEL/table.csv, if present); 'none' for a cold start")
    p.add_argument("--out", type=Path, default=Path("gait_out"), help="output directory (default gait_out)")
    p.add_argument("--no-plot", action="store_true", help="skip gait.png")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="processes for the candidate knee sequences of --knee-sequence auto, searched at "
                        "once (default: all cores)")
    return p


def _pairs(items: Sequence[str] | None, what: str) -> dict[str, float]:
    """NAME=VALUE options; a name given twice is a contradiction."""
    seen: dict[str, float] = {}
    for item in items or ():
        (name, value), = name_values([item], what).items()
        if name in seen:
            raise ValueError(f"{what} {name} given twice")
        seen[name] = value
    return seen


def request_from_args(args) -> GaitRequest:
    """The request the options ask for; contradictory options raise ValueError."""
    if args.all_cycles:
        args.limit_cycle = True
    controls = _pairs(args.control, "--control")
    params = _pairs(args.param, "--param")
    if "slope" in params:
        raise ValueError("give the slope with --slope (degrees, positive uphill), not --param slope")
    for name in ("kappa", "iota"):
        value = getattr(args, name)
        if value is not None:
            if name in controls:
                raise ValueError(f"{name} given twice (--{name} and --control {name}=)")
            controls[name] = value
    if args.limit_cycle:
        for option, value in (("--speed", args.speed), ("--step-length", args.step_length)):
            if value is not None:
                raise ValueError(f"--limit-cycle leaves speed and step length free; drop {option}")
    walker = walker_task(args.model)
    if args.knee_sequence is not None and not walker.has_knees:
        raise ValueError(f"--knee-sequence applies to a walker with knees, not {args.model}")
    mesh = {k: v for k, v in (("method", args.method), ("nodes", args.nodes)) if v is not None}
    return GaitRequest(
        model=args.model, slope_deg=args.slope,
        speed_kmh=None if args.limit_cycle else (DEFAULT_SPEED_KMH if args.speed is None else args.speed),
        step_length=None if args.limit_cycle else (DEFAULT_STEP_LENGTH_M if args.step_length is None else args.step_length),
        fixed_controls=controls, params=params, knee_sequence=args.knee_sequence or AUTO,
        **mesh,
    )


def table_paths(args) -> list[Path]:
    """The gait tables a request may start from: none (``--table none``), the one given, or
    by default the repository's committed tables of the walker, ``results/gaits/MODEL/``
    first, then its other families' (``results/gaits/MODEL_*/``, e.g. ``kneed_free``),
    those that exist."""
    if args.table == "none":
        return []
    if args.table == "default":
        root = REPOSITORY / "results" / "gaits"
        paths = [root / args.model / "table.csv"] + sorted(root.glob(f"{args.model}_*/table.csv"))
        return [p for p in paths if p.is_file()]
    path = Path(args.table)
    if not path.is_file():
        raise ValueError(f"--table {args.table}: no such file")
    return [path]


def summary(gait: Gait) -> str:
    s = gait.solution
    multipliers = np.abs(gait.floquet)
    stability = (f"{'stable' if gait.stable else 'unstable'} (max |Floquet multiplier| {multipliers.max():.3f})"
                 if multipliers.size else "unknown")
    controls = ", ".join(f"{k}={v:.5g}" for k, v in gait.controls.items())
    lines = [
        f"status        {gait.status}" + (f" - {gait.reason}" if gait.reason else ""),
        f"solver        {s.status}, {s.iterations} iterations, {s.wall_time:.2f} s (the reported solve)",
        f"cost          {s.cost:.6g}",
        f"controls      {controls}",
        f"speed         {gait.speed * 3.6:.4f} km/h (re-simulated {gait.resim_speed * 3.6:.4f})",
        f"step length   {gait.step_length:.4f} m (re-simulated {gait.resim_step_length:.4f})",
        f"period        {gait.period:.4f} s",
        f"re-simulation max |x(T+) - x0| = {gait.resim_error:.3g} (tolerance {RESIM_TOL:g}); "
        f"from the transcription's own x0: {gait.transcription_error:.3g}",
        f"stability     {stability}",
    ]
    return "\n".join(lines)


def table_failures(table: Path, request: GaitRequest) -> dict[str, str]:
    """Knee sequences that ``table``'s search found failing at exactly ``request``'s point
    on the request's method and intervals (sequence -> where that is recorded), from the
    row's ``candidates`` column; empty elsewhere. The CLI does not rerun them (unless no
    other candidate is left): that would repeat the table's failed search, e.g.
    strike-release at +4.3 deg (infeasible; minutes)."""
    verdicts = {parts[0]: parts[1] for parts in candidates_at(table, request)}
    return {name: f"failed at this point of {table}" for name, verdict in verdicts.items() if verdict == "failed"}


def table_starts(args, request: GaitRequest) -> tuple[GaitRequest, tuple | None, dict[str, str]]:
    """(the request on the mesh of the first table that can serve it, the warm starts
    (knee sequence -> where its start is from, knee sequence -> start) merged over the
    tables, the first table's start of a sequence winning, the sequences not to rerun:
    ``table_failures`` over the tables)."""
    warm, skipped = None, {}
    for table in table_paths(args):
        try:
            on_mesh = request
            if warm is None and args.method is None and args.nodes is None:   # the table's mesh, if it can serve
                on_mesh = dataclasses.replace(request, **table_mesh(table))
            found = nearest_start(table, on_mesh)
            if found is None:
                continue
            described = {name: found[0] for name in found[1]}
            request, warm = on_mesh, ((described, found[1]) if warm is None else
                                      ({**described, **warm[0]}, {**found[1], **warm[1]}))
        except (ValueError, OSError, KeyError) as exc:
            print(f"  not using {table} for a warm start: {exc}", file=sys.stderr)
    if warm is not None:
        for table in table_paths(args):
            skipped.update({k: v for k, v in table_failures(table, request).items() if k not in skipped})
    return request, warm, skipped


def _find(candidate: GaitRequest, warm: np.ndarray | None, warm_request: GaitRequest | None,
          warm_duals: tuple[np.ndarray, np.ndarray] | None = None, cold_fallback: bool = True,
          touch: bool = False) -> Gait:
    """One candidate, warm-started when given (with the start's multipliers if the table
    stored them, first on quickly built derivatives, ``strategy.search(fast_first=True)``;
    with ``cold_fallback``, a cold start if that fails), judged (``touch``: with the touch
    retry of ``problems.gaits.candidates.find_gait``)."""
    return find_gait(candidate, warm=warm, warm_request=warm_request, warm_duals=warm_duals,
                     cold_fallback=cold_fallback, fast_first=warm_duals is not None, touch=touch)


def continue_from_default(goal: GaitRequest, steps_per_kmh: float = 2.0, steps_per_m: float = 20.0) -> Gait | None:
    """The default gait (5 km/h, 0.7 m, level: the cold search known to succeed), then
    warm solves along a straight path of targets and slope to ``goal`` (at most 0.5 km/h,
    0.05 m and 1.1 deg per step), each from the previous step's optimum. None when the
    default or a step does not converge."""
    start = dataclasses.replace(goal, slope_deg=0.0, speed_kmh=DEFAULT_SPEED_KMH, step_length=DEFAULT_STEP_LENGTH_M)
    gait = find_gait(start)
    if not gait.solution.success:
        return None
    steps = max(1, math.ceil(max(abs(goal.speed_kmh - start.speed_kmh) * steps_per_kmh,
                                 abs(goal.step_length - start.step_length) * steps_per_m,
                                 abs(goal.slope_deg) / SLOPE_STEP_DEG)))
    for k in range(1, steps + 1):
        f = k / steps
        between = goal if k == steps else dataclasses.replace(
            goal, slope_deg=f * goal.slope_deg, speed_kmh=start.speed_kmh + f * (goal.speed_kmh - start.speed_kmh),
            step_length=start.step_length + f * (goal.step_length - start.step_length))
        gait = find_gait(between, warm=gait.solution.w, warm_request=gait.request, cold_fallback=False)
        if not gait.solution.success:
            return None
    return gait


def _run_all(fn: Callable, jobs: Sequence[tuple], workers: int, on_done: Callable) -> list:
    """``fn(*job)`` for each job, in up to ``workers`` fresh processes; results in job order."""
    if workers <= 1 or len(jobs) == 1:
        results = []
        for job in jobs:
            results.append(fn(*job))
            on_done(results[-1])
        return results
    results: list = [None] * len(jobs)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(fn, *job): k for k, job in enumerate(jobs)}
        for future in as_completed(futures):
            results[futures[future]] = future.result()
            on_done(results[futures[future]])
    return results


def _targeted(request: GaitRequest, candidates: Sequence[GaitRequest], warm, workers: int,
              done: Callable, touch: bool = False, later: Sequence[tuple[GaitRequest, float]] = ()
              ) -> tuple[list[Gait], list[str]]:
    """Every candidate from the table's nearest solved point, or cold without one; then each
    deferred (``later``: candidate, its table cost; ``problems.gaits.dominated``) unless a
    solved gait is cheaper than that cost over ``DOMINATED_RATIO``; if none solves, the
    candidates whose warm start failed are retried cold, and if still none solves, each is
    continued from the default gait. (A failed warm start is not retried cold while
    another candidate solved: at 4.3 deg uphill the strike-release candidate, which had no
    gait there, spent minutes on that retry after the free gait was found.)
    Returns the gaits and how each was started."""
    starts = warm[1] if warm else {}

    def run(cs: Sequence[GaitRequest]) -> tuple[list[Gait], list[str]]:
        jobs = []
        for c in cs:
            # a start is (iterate, the request it solved[, its multipliers (lam_g, lam_x)])
            w, solved, duals = (tuple(starts[c.knee_sequence]) + (None,))[:3] if c.knee_sequence in starts else (None,) * 3
            jobs.append((c, w, solved, duals, w is None, touch))
        return _run_all(_find, jobs, workers, done), [
            ("warm start from " + warm[0][c.knee_sequence]) if c.knee_sequence in starts else "cold start" for c in cs]

    gaits, labels = run(candidates)
    cheapest = min((g.solution.cost for g in gaits if g.status == "solved"), default=math.inf)
    rerun = [c for c, cost in later if not cheapest * DOMINATED_RATIO < cost]
    if rerun:
        print(f"  no gait cheaper than the table's {', '.join(c.knee_sequence for c in rerun)}: rerunning", file=sys.stderr)
        more = run(rerun)
        gaits, labels, candidates = gaits + more[0], labels + more[1], list(candidates) + rerun
    if all(g.status != "solved" for g in gaits):
        retry = [c for c in candidates if c.knee_sequence in starts]
        if retry:
            print(f"  no candidate solved: {', '.join(c.knee_sequence for c in retry)} cold ...", file=sys.stderr)
            gaits += _run_all(_find, [(c, None, None, None, True, touch) for c in retry], workers, done)
            labels += ["cold start (after the warm start from the table failed)"] * len(retry)
    default = (DEFAULT_SPEED_KMH, DEFAULT_STEP_LENGTH_M, 0.0)
    if all(g.status != "solved" for g in gaits) and (request.speed_kmh, request.step_length, request.slope_deg) != default:
        print("  no candidate solved: continuing from the default gait (5 km/h, 0.7 m, level) ...", file=sys.stderr)
        more = [g for g in _run_all(continue_from_default, [(c,) for c in candidates], workers, done) if g is not None]
        labels += ["continued from the default gait (5 km/h, 0.7 m, level)"] * len(more)
        gaits += more
    return gaits, labels


def _all_cycles(args, request: GaitRequest, model, start: float) -> int:
    """``--all-cycles``: one line per limit cycle found, DIR/cycle_K.h5 for each that has a
    gait; exit 0 if any cycle was found, else 1."""
    cycles = find_all_cycles(request, workers=args.workers)
    args.out.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter() - start
    for k, cycle in enumerate(cycles):
        print(f"cycle {k}: {cycle_line(cycle)}")
        if cycle.gait is not None:
            write_gait(args.out / f"cycle_{k}.h5", cycle.gait, model, wall_time_s=wall,
                       start=f"limit cycle {k} of --all-cycles ({cycle.found_by})")
    print(f"{len(cycles)} limit cycle(s) found ({wall:.1f} s in all)" + (f"; wrote {args.out}/cycle_K.h5" if cycles else ""))
    return 0 if cycles else FAILED


def main(argv: Sequence[str] | None = None) -> int:
    start = time.perf_counter()
    args = parser().parse_args(argv)
    if args.workers < 1:
        fail(f"--workers must be at least 1, got {args.workers}")
    if problem := output_dir_problem(args.out):
        fail(problem)
    try:
        request = request_from_args(args)
        model = request.build_model()
        table_paths(args)
    except ValueError as exc:
        fail(str(exc))
    request, warm, skipped = table_starts(args, request)
    print(f"searching a {request.model} gait on slope {request.slope_deg:g} deg from "
          + ("; ".join(dict.fromkeys(warm[0].values())) if warm else "the walker's default guess (cold start)")
          + " ...", file=sys.stderr)
    candidates = candidate_requests(request)
    skipped = {k: v for k, v in skipped.items() if k in {c.knee_sequence for c in candidates}}
    if all(c.knee_sequence in skipped for c in candidates):   # nothing left: everything is retried
        skipped = {}
    candidates = tuple(c for c in candidates if c.knee_sequence not in skipped)
    for name, why in skipped.items():
        print(f"  knee sequence {name}: not retried ({why})", file=sys.stderr)
    deferred = dominated(table_paths(args), request, [c.knee_sequence for c in candidates]) if warm else {}
    later = tuple((c, deferred[c.knee_sequence][0]) for c in candidates if c.knee_sequence in deferred)
    candidates = tuple(c for c in candidates if c.knee_sequence not in deferred)
    for name, (_, why) in deferred.items():
        print(f"  knee sequence {name}: deferred ({why})", file=sys.stderr)
    knees = request.walker.has_knees
    if knees:
        print(f"  knee sequences {', '.join(c.knee_sequence for c in candidates)} "
              f"({min(args.workers, len(candidates))} at a time) ...", file=sys.stderr)

    def done(g: Gait | None) -> None:
        if knees and g is not None:
            print(f"  knee sequence {g.request.knee_sequence}: {g.status}, cost {g.solution.cost:.6g} "
                  f"({time.perf_counter() - start:.1f} s)", file=sys.stderr)

    if request.limit_cycle and args.all_cycles:
        return _all_cycles(args, request, model, start)
    if request.limit_cycle:
        gaits, labels = [find_limit_cycle(request, workers=args.workers)], ["limit-cycle search (standing rejected)"]
    else:
        gaits, labels = _targeted(request, candidates, warm, args.workers, done, args.touch, later)
    gait = best_gait(gaits, request.walker.first_solved_wins(request.knee_sequence))
    label = labels[gaits.index(gait)]
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.no_plot:
        plot_gait(args.out / "gait.png", gait, model)
    wall = time.perf_counter() - start
    write_gait(args.out / "gait.h5", gait, model, wall_time_s=wall, start=label)
    print(summary(gait))
    print(f"start         {label}")
    if knees:
        tried = [g.request.knee_sequence + ": " + g.status for g in gaits] + [f"{n}: {w}" for n, w in skipped.items()] \
            + [f"{n}: not rerun, table cost {c:.4g}" for n, (c, _) in deferred.items()
               if n not in {g.request.knee_sequence for g in gaits}]
        print(f"knee sequence {gait.request.knee_sequence}" + (f" (of {', '.join(tried)})" if len(tried) > 1 else ""))
    print(f"wrote {args.out / 'gait.h5'}" + ("" if args.no_plot else f" and {args.out / 'gait.png'}")
          + f" ({wall:.1f} s in all)")
    return 0 if gait.status == "solved" else FAILED


if __name__ == "__main__":
    sys.exit(main())
