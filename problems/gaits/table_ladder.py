"""The ladder retry stage of a gait table: ``python -m problems.gaits.table_ladder DIR``.

Each failed row is computed once more by continuation from a solved point: the solved
point's optimum (its winning knee sequence's iterate and multipliers) is walked to the
failed point along a straight ladder of targets and slope in small rungs (at most
``RUNGS`` = 0.25 km/h, 0.05 m, 0.54 deg apart), each rung one warm IPOPT solve from the
previous rung's optimum and multipliers (at most ``RUNG_MAX_ITER`` iterations); a rung
that does not converge is halved, at most ``MAX_HALVINGS`` times, then the ladder ends. At the point itself the optimum is refined on a finer mesh while its
transcription re-simulates worse than 1e-4 (``strategy.refine``, at most ``--refinements``
times, default 2, 1.5 times the intervals each: 54 -> 81 -> 122, with 3 also 183; only
from within ``REFINE_BELOW``) and judged with the table's
gates (IPOPT converged, transcription and exact re-simulation <= 1e-4, speed and step
length within 1e-3). This is the recipe that solved three +4.3 deg strike-release gaits the table's search did not
(``bench.gaits_uphill --part strike-release-speed-0.5 / -0.9``: 0.25 km/h rungs, then refinement).

With the table's 'thesis' setting a ladder that does not solve the point in the source's
knee sequence (strike-release) goes on in the next one (bent-contact: a heel strike on a
bent knee) from the farthest point it reached, that optimum re-cut into the other
sequence's phases (``walkers.resequenced_guess``), as the table's converted starts;
except where ``table_rules.skip_continuation`` says no continuation ever converged a rung
on the committed table, and a ladder no continuation follows halves no rung that ended as
no solved ladder's did (``table_rules.stop_halving``; ``--continuation always``: neither).

The budget is independent of the machine's load: every solve is capped in iterations
(``RUNG_MAX_ITER`` per rung, ``WARM_MAX_ITER`` per refinement) and at ``MAX_RESTORATIONS``
restoration-phase entries, never at a wall time. (The table's first pass capped each point at 120 s of wall time, NLP builds
included: a worker that had to build an NLP under load spent its budget before IPOPT's
first iteration, and 76 of the committed table's 103 failures ended on a wall-time cap.)
The scheduler's hard limit (``--safety-s``, 1.5 x that + 60 s) only ends a worker that
hangs.

Order (``table_ladder_pick``): the failed point with the nearest solved source
(``ladder_distance``: grid steps, a slope step counting ``SLOPE_WEIGHT``) first, so that
points solved by the stage become sources of the next; each row gets at most
``--attempts`` ladders, each from another source (``--again``: that many more). A ladder
that converges at the point with its transcription within 1e-4 and its exact orbit not is
solved once more on a finer mesh (``table_near``). The table keeps its settings columns; ``point_method`` reads
``ladder from (km/h, m, deg) at gait code C`` on every row the stage computes, solved or
not, and the evidence says which rungs converged and what the point gave, with the earlier
attempts after it (' || earlier attempt: ').
"""

from __future__ import annotations

import csv
import functools
import math
import re
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Sequence

import numpy as np

from ocp.hybrid import step_layout
from ocp.resample import resample_guess
from ocp.solve import Solution, SolverOptions
from problems.common.cli import Parser, fail
from problems.gaits.candidates import candidate_requests
from problems.gaits.request import GaitRequest
from problems.gaits.judge import TRANSCRIPTION_TOL, Gait, judge
from problems.gaits.step import step_problem
from problems.gaits.strategy import (MAX_REFINEMENTS, MAX_RESTORATIONS, REFINE_FACTOR, WARM_MAX_ITER, WARM_OPTIONS,
                                     cached_solver, nlp_parameters, refine, transcription_error)
from problems.gaits.table_journal import journal_writer
from problems.gaits.table_points import (AXES, TableConfig, gait_row, pack_payload, point_request, unpack_duals,
                                         unpack_payload_sources)
from problems.gaits.table_schedule import run_table
from problems.gaits.table_counts import LADDER_METHOD, counts
from problems.gaits.table_ladder_pick import ATTEMPTS, MAX_DISTANCE, ORDERS, SAFETY_S, LadderRetry
from problems.gaits.table_near import STORED_REFINEMENTS, finest, near_refined
from problems.gaits.table_rules import CONTINUATION_CHOICES, skip_continuation, stop_halving
from problems.gaits.table_touch import POINT_METHOD, solved_in, stage_seed, stage_store, stage_table
from problems.gaits.table_version import gait_code_version
from problems.gaits.walkers import MODELS, resequenced_guess

RUNGS = {"speed_kmh": 0.25, "step_length_m": 0.05, "slope_deg": 0.54}
"""Largest change per rung along each axis (km/h, m, deg): half a KW grid step in speed
and step length (the +4.3 speed chains' 0.25 km/h), a quarter in slope."""
RUNG_MAX_ITER = 120
"""Iteration cap of one rung's warm solve. Of the rungs that converged in the +4.3 deg
speed chains and the stage's first ladders 3 of 19 needed more (201-267 iterations,
58-68 s at load 9-10), while a rung that fails runs to its cap with iterations that slow
down (two such rungs were still running after 8 minutes): a failed rung is halved instead
(``MAX_HALVINGS``), and a shorter rung needs fewer iterations."""
RUNG_MAX_CPU_S = 90.0
"""CPU-time cap (s, IPOPT ``max_cpu_time``: the worker's own CPU seconds, not the machine's
load) of one rung's warm solve. Every converged rung the committed KW table records took
<= 68.2 s of wall time (so of CPU time too), while failing rungs ran 120 iterations in up
to 1114 s of wall time (session 13, a 1-quarter core: the late iterations of a failing
solve slow down): a cap no converged rung on record reached."""
MAX_HALVINGS = 2
REFINE_BELOW = 1e-2
"""The optimum at the point is refined only when its transcription re-simulates within
this (rad, rad/s): the +4.3 deg optima refined into gaits had 1.0e-3 and 1.7e-3
(``bench.gaits_uphill``); an error of order 1 is another orbit, which a finer mesh of the
same optimum does not reach (and on the loaded machine 2 refinements cost minutes), except
a passing scuff, which refined away at +4.3 deg in gaits-nlp's speed chains
(``bench.gaits_reach --refine-below inf``, ``results/bench/gaits_reach.md``): ``--refine-below``."""
INTERRUPTED = 130


def rungs(start: Mapping[str, float], goal: Mapping[str, float]) -> list[dict[str, float]]:
    """The ladder's targets from ``start`` (excluded) to ``goal`` (included, exactly) on a
    straight line, no two rungs more than ``RUNGS`` apart on any axis."""
    count = max(1, max(math.ceil(abs(goal[a] - start[a]) / RUNGS[a] - 1e-9) for a in AXES))
    steps = [{a: start[a] + k / count * (goal[a] - start[a]) for a in AXES} for k in range(1, count)]
    return steps + [{a: float(goal[a]) for a in AXES}]


def source_optimum(config: TableConfig, payload: np.ndarray) -> tuple[dict, str, np.ndarray, tuple | None]:
    """(source point, knee sequence, its iterate resampled onto the table's intervals, its
    multipliers when that needed no resampling, else None) of the winning candidate stored
    in a solved point's ``payload`` (the first candidate with its own iterate when the
    payload has no multipliers)."""
    point, found = unpack_payload_sources(payload)
    names = config.walker.candidates(config.knee_sequence)
    duals = unpack_duals(payload)
    own = [k for k, f in enumerate(found) if f is not None and all(math.isclose(f[0][a], point[a], abs_tol=1e-12)
                                                                    for a in AXES)]
    if not own:
        raise ValueError(f"the payload of {point} holds no optimum of its own")
    winner = duals[0] if duals is not None and duals[0] in own else own[0]
    sequence, w = names[winner], found[winner][1]
    request = dict_request(config, point, sequence)
    base = step_problem(request, request.build_model(), request.intervals)
    intervals = request.intervals
    for level in range(STORED_REFINEMENTS + 1):
        problem = base if level == 0 else step_problem(request, base.model, intervals)
        if step_layout(problem).size == w.size:
            if level == 0:
                return point, sequence, w, None if duals is None or duals[0] != winner else (duals[1], duals[2])
            guess = resample_guess(problem, step_layout(problem).unpack(w), base)
            return point, sequence, step_layout(base).pack(guess), None
        intervals = int(math.ceil(REFINE_FACTOR * intervals))
    raise ValueError(f"the optimum stored at {point} fits none of the table's meshes")


def dict_request(config: TableConfig, point: Mapping[str, float], sequence: str) -> GaitRequest:
    """The table's request at ``point`` for one knee sequence."""
    return candidate_requests(point_request(config, dict(point)))[list(config.walker.candidates(
        config.knee_sequence)).index(sequence)]


def _where(point: Mapping[str, float]) -> str:
    """'(km/h, m, deg)' of a point, as the table's evidence names points."""
    return f"({point['speed_kmh']:g} km/h, {point['step_length_m']:g} m, {point['slope_deg']:g} deg)"


def climb(config: TableConfig, source: Mapping[str, float], sequence: str, w: np.ndarray,
          duals: tuple[np.ndarray, np.ndarray] | None, goal: Mapping[str, float],
          note: Callable[[str], None] = lambda text: None,
          halve: Callable[[str], str | None] = lambda status: None) -> tuple[Solution | None, list[str], dict, np.ndarray]:
    """Walk ``sequence``'s optimum ``w`` (multipliers ``duals`` or None) at ``source`` to
    ``goal`` along :func:`rungs`, one warm solve per rung (at most ``RUNG_MAX_ITER``
    iterations and ``RUNG_MAX_CPU_S`` of CPU time); a rung that does not converge is halved (from the last converged rung), at
    most ``MAX_HALVINGS`` times per ladder, unless the last converged point is the rung
    itself (a converted optimum solved at its own point: its "half" is the same NLP from the
    same iterate, and IPOPT repeats the same solve: 19 of 19 such repeats on the committed
    table ended as the solve they repeated, 1121 s of 5454, ``bench.gaits_failures_rules``),
    nor where ``halve(status)`` gives a reason (after the rung's line). Returns (the goal's solution if it was reached,
    else None; one line per solve; the last point reached and its optimum)."""
    options = SolverOptions(max_iter=RUNG_MAX_ITER, extra={**WARM_OPTIONS, "max_cpu_time": RUNG_MAX_CPU_S})
    lines: list[str] = []
    at, todo, halvings = dict(source), rungs(source, goal), 0
    while todo:
        rung = todo[0]
        request = dict_request(config, rung, sequence)
        _, solver = cached_solver(request, request.intervals, options)
        start = time.perf_counter()
        solution = solver.solve(w, nlp_parameters(request), math.inf, duals, max_restorations=MAX_RESTORATIONS)
        lines.append(f"{_where(rung)} IPOPT {solution.status}, {solution.iterations} iterations, "
                     f"{time.perf_counter() - start:.1f} s")
        note(f"{sequence} ladder rung {lines[-1]}")
        stop = None if solution.success else halve(solution.status)
        if solution.success:
            at, w, duals = todo.pop(0), solution.w, (solution.lam_g, solution.lam_x)
        elif halvings < MAX_HALVINGS and any(not math.isclose(at[a], rung[a], abs_tol=1e-12) for a in AXES) and not stop:
            halvings += 1
            todo.insert(0, {a: (at[a] + rung[a]) / 2 for a in AXES})
        else:
            lines[-1] += f" ({stop})" if stop and halvings < MAX_HALVINGS else ""
            return None, lines, at, w
    return solution, lines, at, w


def converted(config: TableConfig, at: Mapping[str, float], sequence: str, w: np.ndarray, other: str) -> np.ndarray:
    """``sequence``'s optimum ``w`` at ``at`` re-cut into the phases of the knee sequence
    ``other`` (``walkers.resequenced_guess``, as the table's converted starts)."""
    source, target = dict_request(config, at, sequence), dict_request(config, at, other)
    model = source.build_model()
    problem, goal = step_problem(source, model, source.intervals), step_problem(target, model, target.intervals)
    return step_layout(goal).pack(resequenced_guess(problem, step_layout(problem).unpack(w), goal, other))


def attempt(config: TableConfig, start: Mapping[str, float], sequence: str, w: np.ndarray,
            duals: tuple[np.ndarray, np.ndarray] | None, point: dict, note: Callable[[str], None],
            halve: Callable[[str], str | None] = lambda status: None,
            refine_below: float = REFINE_BELOW,
            levels: int = MAX_REFINEMENTS) -> tuple[Gait | None, str, dict, np.ndarray]:
    """One ladder of ``sequence`` from ``start`` to ``point``, then (refined within
    ``refine_below``, at most ``levels`` times) judged, a near miss once more on a finer mesh
    (``table_near``, at most ``levels`` above the table's): (the gait, None if the ladder
    stopped; its evidence; the last point reached and its optimum)."""
    solution, lines, at, w = climb(config, start, sequence, w, duals, point, note, halve)
    head = f"{sequence} ladder from {_where(start)} in {len(rungs(start, point))} rungs: " + "; ".join(lines)
    if solution is None:
        return None, f"{head}: stopped after {len(lines)} solves", at, w
    request = dict_request(config, point, sequence)
    model = request.build_model()
    error = transcription_error(model, solution)
    refinements, log = levels if TRANSCRIPTION_TOL < error <= refine_below else 0, []
    gait, near = near_refined(judge(*refine(request, model, step_problem(request, model, request.intervals), solution,
                                            SolverOptions(max_iter=WARM_MAX_ITER), refinements, log=log)),
                              finest(request.intervals, levels))
    verdict = gait.status if gait.status == "solved" else f"{gait.status} ({gait.reason})"
    note(f"{sequence} ladder at the point: {verdict} on {gait.request.intervals} intervals")
    return gait, (f"{head}; transcription error {error:.2g} on {request.intervals} intervals, "
                  + (f"refined ({refinement_notes(log)}), " if refinements else "not refined, ") + f"judged on {gait.request.intervals} "
                  f"intervals: {verdict}, cost {gait.solution.cost:.4g}, IPOPT {gait.solution.status}{near}"), at, w


def refinement_notes(log: Sequence[str]) -> str:
    """``strategy.refine``'s log lines ('refinement at (...) on N: IPOPT S, I iterations, T s')
    as 'N intervals S in I iterations, T s; ...': worded so that the evidence's readers
    (``table_failures``, ``bench.gaits_failures_rules``) take them for neither a rung nor
    the verdict's IPOPT status."""
    notes = []
    for line in log:
        found = _REFINEMENT.search(line)
        notes.append(f"{found[1]} intervals {found[2]} in {found[3]} iterations, {found[4]} s" if found else
                     line.replace("IPOPT ", ""))
    return "; ".join(notes) or "no solve"


_REFINEMENT = re.compile(r"on (\d+): IPOPT (\w+), (\d+) iterations, ([0-9.]+) s")


def solve_ladder(config: TableConfig, version: str, budget_s: float, point: dict, warm: np.ndarray,
                 progress: str | None = None, continuation: str = "rule",
                 refine_below: float = REFINE_BELOW, levels: int = MAX_REFINEMENTS) -> tuple[dict, np.ndarray | None]:
    """The row and payload (None unless solved) of the ladder from the solved point whose
    payload is ``warm`` to ``point`` (module docstring): in the source's knee sequence, and
    where that is not solved, with 'thesis', once more in the next sequence of the family
    (bent-contact after strike-release) from the farthest point the first ladder reached,
    its optimum converted, unless ``table_rules.skip_continuation(point, ..., continuation)``
    skips it. ``budget_s`` is the scheduler's hard-limit base only: no solve is capped in
    wall time. ``progress``: the journal. ``levels``: refinements at the point (``attempt``)."""
    note = journal_writer(progress) if progress is not None else (lambda text: None)
    names = list(config.walker.candidates(config.knee_sequence))
    row: dict = {"status": "failed", "intervals_used": config.nodes or config.walker.default_intervals}
    try:
        source, sequence, w, duals = source_optimum(config, warm)
    except ValueError as exc:                     # e.g. a touch retry's optimum: another layout
        return {**row, "reason": f"no ladder: {exc}", "evidence": f"no ladder: {exc}"}, None
    row[POINT_METHOD] = f"{LADDER_METHOD} from {_where(source)} at gait code {version}"
    note(f"{sequence} ladder from {_where(source)}: started")
    tried, texts, gait = [], [], None
    while True:
        k = names.index(sequence)
        last = not config.walker.first_solved_wins(config.knee_sequence) or k + 1 >= len(names) \
            or skip_continuation(point, False, continuation) is not None
        gait, text, at, w_at = attempt(config, source, sequence, w, duals, point, note,
                                       lambda status: stop_halving(status, last, continuation), refine_below=refine_below,
                                       levels=levels)
        tried.append((sequence, gait))
        texts.append(text)
        if (gait is not None and gait.status == "solved") or not config.walker.first_solved_wins(
                config.knee_sequence) or k + 1 >= len(names):
            break
        skip = skip_continuation(point, gait is not None, continuation)
        if skip is not None:
            texts[-1] += f"; {names[k + 1]} not tried: {skip}"
            break
        source, w, duals = at, converted(config, at, sequence, w_at, names[k + 1]), None
        sequence = names[k + 1]
        note(f"{sequence} ladder from {_where(source)}, converted: started")
        texts[-1] += f"; then {sequence} from {_where(source)}, converted"
    judged = [(s, g) for s, g in tried if g is not None]
    sequence, gait = judged[-1] if judged else tried[-1]
    status = {s: (f"{s}:{g.status}:{g.solution.cost:.6g}" if g is not None else f"{s}:failed") for s, g in tried}
    row.update({"knee_sequence": sequence, "evidence": " | ".join(texts),
                "candidates": " ".join(status.get(n, f"{n}:not-tried") for n in names)})
    if gait is None:
        return {**row, "reason": f"ladder stopped: {texts[-1].rsplit('; ', 1)[-1]}"}, None
    row.update(gait_row(gait, gait.request.build_model()))
    if gait.status != "solved":
        return row, None
    k = names.index(sequence)
    return row, pack_payload(point, [gait.solution if n == sequence else None for n in names], (), k)


def parser() -> Parser:
    """The stage's command line (bad input: one line, exit 2)."""
    p = Parser(prog="python -m problems.gaits.table_ladder", description=__doc__.split("\n\n")[1])
    p.add_argument("directory", type=Path, help="table directory (its table.csv and table.warm/)")
    p.add_argument("--model", choices=MODELS, default="kneed", help="walker model of the table (default kneed)")
    p.add_argument("--attempts", type=int, default=ATTEMPTS, help=f"ladders per failed row (default {ATTEMPTS})")
    p.add_argument("--max-distance", type=float, default=MAX_DISTANCE,
                   help=f"farthest source in weighted grid steps (default {MAX_DISTANCE:g})")
    p.add_argument("--safety-s", type=float, default=SAFETY_S,
                   help=f"hard-limit base of one ladder in s (default {SAFETY_S:g}; no solve is capped in wall time)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--continuation", choices=CONTINUATION_CHOICES, default="rule",
                   help="the stage's rules (table_rules: where to continue in bent-contact, where not to halve a "
                        "rung; default) or none ('always')")
    p.add_argument("--points", help="only these failed rows: 'km/h,m,deg;km/h,m,deg;...' (default all)")
    p.add_argument("--sources", help="ladders start only from these solved points: 'km/h,m,deg;...' (default any)")
    p.add_argument("--refine-below", type=float, default=REFINE_BELOW,
                   help=f"refine the optimum at the point from this transcription error on (default {REFINE_BELOW:g}; "
                        "inf: always, e.g. a passing scuff that refines away)")
    p.add_argument("--refinements", type=int, default=MAX_REFINEMENTS,
                   help=f"mesh refinements at the point, {REFINE_FACTOR:g} times the intervals each (default "
                        f"{MAX_REFINEMENTS}: 54 -> 81 -> 122 on the KW table; at most {STORED_REFINEMENTS}: 183)")
    p.add_argument("--again", action="store_true", help="count no earlier ladder of a row (its evidence's): "
                                                        "--attempts more each, from any source")
    p.add_argument("--new", type=int, help="at most this many ladders per row in this run, each from a source "
                                           "not in its evidence (instead of --attempts; a breadth-first pass)")
    p.add_argument("--order", choices=ORDERS, default="distance",
                   help="which source a row's next ladder starts from: the nearest ('distance', default) or by "
                        "direction, speed then step length then both, slope last ('direction')")
    p.add_argument("--summary", action="store_true", help="print the table's counts (solved per slope, the "
                                                          "stage's rows and their times) and solve nothing")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the stage on ``DIR/table.csv`` in place (rows replaced as they finish; Ctrl-C
    stops after the points in flight, exit 130); exit 0 when done."""
    start = time.perf_counter()
    args = parser().parse_args(argv)
    path = stage_table(args.directory, args.model, "ladder")
    for name, value, low in (("--attempts", args.attempts, 1), ("--workers", args.workers, 1),
                             ("--max-distance", args.max_distance, 1), ("--safety-s", args.safety_s, 1)):
        if not (math.isfinite(value) and value >= low):
            fail(f"{name} must be >= {low}, got {value}")
    if args.new is not None and (args.new < 1 or args.again):
        fail(f"--new must be >= 1 and without --again, got {args.new}{' with --again' if args.again else ''}")
    if not 0 <= args.refinements <= STORED_REFINEMENTS:
        fail(f"--refinements must be 0..{STORED_REFINEMENTS}, got {args.refinements}")
    if not args.refine_below > TRANSCRIPTION_TOL:
        fail(f"--refine-below must be > {TRANSCRIPTION_TOL:g}, got {args.refine_below}")
    if args.summary:
        with open(path, newline="", encoding="utf-8") as fh:
            print(counts(list(csv.DictReader(fh))))
        return 0
    grid, fields, config, store = stage_store(path, args.model)
    rows = store.rows()
    before = sum(store.has_payload(i) for i in rows)
    picked = []
    for option in (args.points, args.sources):
        try:
            picked.append(None if option is None else {grid.index(dict(zip(grid.names, (float(v) for v in p.split(",")))))
                                                       for p in option.split(";")})
        except ValueError:
            fail(f"--points/--sources: not grid points 'km/h,m,deg;...': {option!r}")
    chooser = LadderRetry(grid, rows, args.attempts, args.max_distance, args.safety_s, *picked, again=args.again,
                          new=args.new, order=args.order)
    print(f"ladder retry stage: {len(chooser.pending)} failed rows, {before} solved of {grid.size}", file=sys.stderr)
    seed = stage_seed(grid)
    solve = functools.partial(solve_ladder, config, gait_code_version(), continuation=args.continuation,
                              refine_below=args.refine_below, levels=args.refinements)
    try:
        summary = run_table(grid, solve, store, seed, args.safety_s, workers=args.workers, journal=True,
                            chooser=chooser)
    except KeyboardInterrupt:
        return INTERRUPTED
    solved = solved_in(path, grid, fields)
    print(f"ladder retry stage: {summary.computed} ladders, {summary.solved} solved; table solved {before} -> "
          f"{solved} of {grid.size} in {time.perf_counter() - start:.1f} s")
    return INTERRUPTED if summary.interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
