"""Issue 16 item 1 on the Kneed Walker table's converged failures: is a transcription's
re-simulation error discretisation or structure, and which lever makes it exact?

Each listed point is re-solved warm from a solved neighbour's stored optimum and
multipliers (``results/gaits/kneed/table.warm``), in problem variants:

  * ``table``: the walker's step problem, as the table solves it;
  * ``unlocked-margin``: the same with the 1-mrad knee-limit margin also on a limit the
    knee sequence never locks (``ocp.hybrid.StepProblem.unlocked_margin``: bent-contact's
    swing knee, whose optima may graze its limit mid-swing);
  * ``table-finer``: the ``table`` optimum re-solved on 1.5 times the intervals (the
    search's own mesh refinement), a discretisation check.

Every converged solution is judged (``problems.gaits.judge``) and diagnosed
(``bench.gaits_exact_diagnose.diagnose``): the exact flow's events from the transcription's first state beside
the transcription's phase boundaries (an event the transcription does not have is
structure), the least distance of each knee limit and of the swing foot from the ground at
the collocation points and on the method's interpolant between them (8 samples per
interval: a dip between points the constraints do not see), the re-simulation error, and
per phase the largest growth rate of the linearised dynamics (:func:`growth`, 1/s).

``python -m bench.gaits_exact [--cap S] [--point KMH,M,DEG:FROM_KMH,FROM_M,FROM_DEG:SEQ ...]``
writes ``results/bench/gaits_exact.json`` after every solve (a job stopped by its timeout
keeps what it has; rows of other runs are kept, a point's variant replaced by its rerun)
and the solved touch gaits' (and the failed table optima's: key ``table/POINT``) first
state, controls, iterate and phase ends to ``gaits_exact.npz``. Speeds km/h, lengths m, slopes deg, times s, angles rad.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import random
import sys
import time
from pathlib import Path

import numpy as np

from bench.gaits_uphill_energy import load_store, parse_point, save_store
from ocp.hybrid import build_step_nlp
from ocp.resample import resample_guess
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import SolverOptions
from ocp.stride import stride
from problems.common.atomic import atomic_path
from problems.gaits.gait_file import read_gait
from problems.gaits.gait_regate import _model_of
from bench.gaits_exact_diagnose import growth, summary
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, stored_duals, stored_gait, stored_iterates, table_config
from problems.gaits.strategy import WARM_OPTIONS, CappedSolver, nlp_parameters
from problems.gaits.swing_lock import resequenced, touch_problem, touch_split

TABLE = Path("results/gaits/kneed/table.csv")
POINTS = (((4.5, 0.8, -4.3), (4.0, 0.8, -4.3), "bent-contact"),
          ((3.5, 0.8, -4.3), (4.0, 0.8, -4.3), "bent-contact"),
          ((4.0, 0.9, -4.3), (4.0, 0.8, -4.3), "bent-contact"))
"""(point, solved neighbour whose stored optimum starts it, knee sequence): the committed
table's converged bent-contact failures next to its bent-contact gait at 4 km/h 0.8 m
-4.3 deg (transcription errors 1.3e-3, 1.1e-2, 1.6e-2 there)."""
VARIANTS = {"table": {}, "unlocked-margin": {"unlocked_margin": True}}


def table_row(table: dict, point: tuple[float, float, float]) -> int:
    """Index of the committed table's row at ``(speed km/h, step m, slope deg)``."""
    axes = ("speed_kmh", "step_length_m", "slope_deg")
    hits = [k for k in range(len(table["status"]))
            if all(math.isclose(float(table[a][k]), v, abs_tol=1e-9) for a, v in zip(axes, point))]
    if not hits:
        raise ValueError(f"no table row at {point}")
    return hits[0]


def _request(point, sequence: str, config) -> GaitRequest:
    return GaitRequest(model="kneed", speed_kmh=point[0], step_length=point[1], slope_deg=point[2],
                       method=config.method, nodes=config.nodes, knee_sequence=sequence)


def run(points, cap: float, save, found: dict, variants=tuple(VARIANTS)) -> list[dict]:
    table = read_table(TABLE)
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    built: dict = {}
    rows: list[dict] = []
    for point, start, sequence in points:
        k = table_row(table, start)
        config = table_config(table, "kneed", k)
        iterate = stored_iterates(TABLE.with_suffix(".warm"), table, k, config).get(sequence)
        duals = stored_duals(TABLE.with_suffix(".warm"), table, k, config).get(sequence)
        request = _request(point, sequence, config)
        model = request.build_model()
        for variant, changes in ((v, VARIANTS[v]) for v in variants):
            row = dict(point=list(point), start=list(start), sequence=sequence, variant=variant)
            if iterate is None:
                rows.append({**row, "skipped": "no stored optimum of that sequence at the start point"})
                continue
            key = (sequence, request.nodes, variant)
            if key not in built:
                t0 = time.perf_counter()
                problem = dataclasses.replace(step_problem(request, model, request.intervals),
                                              slope_parameter=True, **changes)
                kinds: list[str] = []
                nlp = build_step_nlp(problem, kinds)
                built[key] = problem, CappedSolver(nlp, exact_derivatives(nlp), options), kinds
                row["build_s"] = round(time.perf_counter() - t0, 2)
            problem, solver, kinds = built[key]
            t0 = time.perf_counter()
            solution = solver.solve(iterate, nlp_parameters(request), cap, duals)
            row.update(summary(request, model, problem, solution, time.perf_counter() - t0, kinds))
            rows.append(row)
            print(json.dumps({k: v for k, v in row.items() if k != "diagnosis"}, default=float), file=sys.stderr,
                  flush=True)
            save(rows)
            if variant == "table" and solution.success and row.get("transcription_error", 0) > 1e-4:
                found["table/" + "_".join(f"{v:g}" for v in point)] = _state(problem, solution)
                rows.append(_finer(request, model, problem, solution, cap, row))
                save(rows)
                rows.append(_touch(request, model, problem, solution, cap, row, found))
                save(rows)
    return rows


def _finer(request, model, problem, solution, cap, base: dict) -> dict:
    """The ``table`` optimum re-solved on 1.5 times the intervals (discretisation check)."""
    intervals = int(math.ceil(1.5 * problem.intervals))
    finer = dataclasses.replace(request, nodes=intervals)
    fine_problem = dataclasses.replace(step_problem(finer, model, intervals), slope_parameter=True)
    nlp = build_step_nlp(fine_problem)
    solver = CappedSolver(nlp, exact_derivatives(nlp), SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS)))
    guess = nlp.layout.pack(resample_guess(problem, solution.values, fine_problem))
    t0 = time.perf_counter()
    fine = solver.solve(guess, nlp_parameters(finer), cap)
    row = dict(point=base["point"], start=base["start"], sequence=base["sequence"], variant="table-finer",
               intervals=intervals)
    row.update(summary(finer, model, fine_problem, fine, time.perf_counter() - t0))
    print(json.dumps({k: v for k, v in row.items() if k != "diagnosis"}, default=float), file=sys.stderr, flush=True)
    return row


def _state(problem, solution) -> dict:
    """First state, controls, iterate and phase ends (s) of a solution, for the .npz."""
    values = solution.values
    return dict(x_ocp=np.asarray(values["X0"])[0], p=np.asarray(values["P"]).ravel(), w=solution.w,
                intervals=np.asarray(problem.intervals),
                phase_ends=np.cumsum([float(np.asarray(values[f"T{i}"]).squeeze()) for i in range(len(problem.phases))]))


def _touch(request, model, problem, solution, cap, base: dict, found: dict) -> dict:
    """The ``table`` optimum re-solved with a touch of the swing knee's limit where it grazes
    it (``problems.gaits.swing_lock.touch_split``): a phase boundary with the knee strike
    (4.6) the exact flow takes there, the knee free after it (the ``touch`` variant). A
    solved gait's first state, controls and phases go into ``found``."""
    modes, fractions = touch_split(problem, solution.values)
    target = touch_problem(request, problem.intervals, modes, fractions)
    kinds: list[str] = []
    nlp = build_step_nlp(target, kinds)
    solver = CappedSolver(nlp, exact_derivatives(nlp), SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS)))
    guess = nlp.layout.pack(resequenced(problem, solution.values, target, fractions))
    t0 = time.perf_counter()
    touched = solver.solve(guess, nlp_parameters(request), cap)
    row = dict(point=base["point"], start=base["start"], sequence=base["sequence"], variant="touch",
               phases=[[list(m) for m in mode] for mode in modes], fractions=[round(f, 5) for f in fractions])
    row.update(summary(request, model, target, touched, time.perf_counter() - t0, kinds))
    if row.get("verdict") == "solved":
        key = "_".join(f"{v:g}" for v in base["point"])
        found[key] = dict(_state(target, touched), fractions=np.asarray(fractions),
                          modes=np.asarray([[list(m) for m in mode] for mode in modes], float))
    print(json.dumps({k: v for k, v in row.items() if k != "diagnosis"}, default=float), file=sys.stderr, flush=True)
    return row


def chain(found: dict, key: str, points, cap: float, save, clearance_margin: float = 0.0) -> list[dict]:
    """Continuation of the solved touch gait ``found[key]`` to ``points`` in order (its
    phases, touch and interval split kept; each solve warm from the previous optimum and
    its multipliers): the touch family next to a table failure it fixed; with
    ``clearance_margin`` (m) the swing foot keeps that far off the ground while ahead of the
    stance foot (``ocp.hybrid.StepProblem.clearance_margin``)."""
    source = found[key]
    modes = tuple(tuple(tuple(bool(b) for b in m) for m in mode) for mode in source["modes"])
    first = points[0]
    request = GaitRequest(model="kneed", speed_kmh=first[0], step_length=first[1], slope_deg=first[2],
                          method="radau5", nodes=int(source["intervals"]), knee_sequence="bent-contact")
    model = request.build_model()
    target = dataclasses.replace(touch_problem(request, request.nodes, modes, list(source["fractions"])),
                                 clearance_margin=clearance_margin)
    kinds: list[str] = []
    t0 = time.perf_counter()
    nlp = build_step_nlp(target, kinds)
    solver = CappedSolver(nlp, exact_derivatives(nlp), SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS)))
    build_s = round(time.perf_counter() - t0, 2)
    w, duals, came = source["w"], None, key
    rows: list[dict] = []
    for point in points:
        request = dataclasses.replace(request, speed_kmh=point[0], step_length=point[1], slope_deg=point[2])
        t0 = time.perf_counter()
        solution = solver.solve(w, nlp_parameters(request), cap, duals)
        row = dict(point=list(point), start=came, sequence="bent-contact", build_s=build_s,
                   variant="touch-chain" + (f"/clearance-margin {clearance_margin:g} m" if clearance_margin else ""))
        row.update(summary(request, model, target, solution, time.perf_counter() - t0, kinds))
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if k != "diagnosis"}, default=float), file=sys.stderr,
              flush=True)
        save(rows)
        if solution.success:
            w, duals, came = solution.w, (solution.lam_g, solution.lam_x), "_".join(f"{v:g}" for v in point)
    return rows


FREE_FILES = tuple(Path(f"results/gaits/kneed_free/gait_slope_{s}.h5") for s in ("-4.3", "+0.0", "+4.3"))


def stored_files(paths=FREE_FILES) -> list[dict]:
    """The stored free-family gait files (Hermite-Simpson 90): the exact flow's events from
    each transcription's first state and its error at the end of the step, and the largest
    deviation at the transcription's points before it (the flow sampled every 0.5 ms and
    interpolated linearly: <= ~2e-6 of interpolation error; rad, rad/s):
    a deviation growing without an extra event is discretisation (amplified by the unstable
    flow), not structure."""
    rows = []
    for path in paths:
        data = read_gait(path)
        model = _model_of(path, data)
        t, X = np.asarray(data["t"]), np.asarray(data["x"])
        p = model.control_vector({k: float(v) for k, v in data["control"].items()})
        flow = stride(model, X[0], p, t_max=3 * float(t[-1]) + 1.0, max_step=5e-4)
        inside = t < flow.trajectory.events[0].time - 1e-9
        times, states = flow.trajectory.times, flow.trajectory.states
        sampled = np.column_stack([np.interp(t[inside], times, col) for col in states.T])
        deviation = np.abs(sampled - X[inside]).max(axis=1)
        rows.append(dict(point=str(path), variant="stored-file", method=str(data["attrs"].get("method")),
                         intervals=int(data["attrs"].get("intervals", 0)),
                         flow_events=[[round(e.time, 5), e.kind] for e in flow.trajectory.events],
                         transcription_error=float(np.max(np.abs(flow.x_plus - X[0]))),
                         deviation_quartiles=[float(np.max(deviation[: max(1, int(f * deviation.size))]))
                                              for f in (0.25, 0.5, 0.75, 1.0)]))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


def clearance_survey(sample: int, seed: int) -> list[dict]:
    """``sample`` solved rows of the committed table (``random.sample`` with ``seed``): the
    least swing-foot clearance (m) at the stored optimum's interior points and how far the
    swing foot is ahead of the stance foot there (m, the simulator's armed distance), with
    the growth rate of the linearised dynamics per phase (1/s, ``growth``)."""
    table = read_table(TABLE)
    solved = [k for k in range(len(table["status"])) if table["status"][k] == "solved"]
    rows = []
    for k in random.Random(seed).sample(solved, min(sample, len(solved))):
        gait = stored_gait(TABLE.with_suffix(".warm"), table, k, table_config(table, "kneed", k))
        if gait is None:
            continue
        model = gait.request.build_model()
        guard = np.array([[float(np.asarray(v).squeeze()) for v in model.heel_strike(x)] for x in gait.states[1:-1]])
        i = int(np.argmin(guard[:, 0]))
        rows.append(dict(point=[float(table[a][k]) for a in ("speed_kmh", "step_length_m", "slope_deg")],
                         variant="clearance-survey", sequence=str(table["knee_sequence"][k]),
                         least_clearance_m=float(guard[i, 0]), ahead_m=float(guard[i, 1]),
                         at_s=float(gait.times[1:-1][i]), period_s=float(gait.period),
                         max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None,
                         growth_per_phase=[round(growth(model, np.asarray(gait.solution.values["P"]).ravel(),
                                                        np.asarray(gait.solution.values[f"X{i}"]), ph.locked), 2)
                                           for i, ph in enumerate(gait.problem.phases)]))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    return rows


def write_rows(path: Path, command: str, rows: list[dict]) -> None:
    """Write ``rows`` into the JSON at ``path`` atomically, keeping the rows of earlier runs
    except those of the same point, variant (and bounds) as a new one; each row records the
    command that made it."""
    def key(row):
        return json.dumps([row.get("point"), row.get("variant"), row.get("sequence")])
    old = json.loads(path.read_text())["rows"] if path.exists() else []
    fresh = [{**row, "command": row.get("command", command)} for row in rows]
    keys = {key(row) for row in fresh}
    merged = [row for row in old if key(row) not in keys] + fresh
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(dict(rows=merged), indent=1, default=float) + "\n")


def _parse(text: str):
    try:
        point, start, sequence = text.split(":")
    except ValueError:
        raise argparse.ArgumentTypeError(f"a point is KMH,M,DEG:KMH,M,DEG:SEQUENCE, got {text!r}") from None
    return parse_point(point), parse_point(start), sequence


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_exact", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--point", action="append", type=_parse,
                   help="KMH,M,DEG:FROM_KMH,FROM_M,FROM_DEG:SEQUENCE (repeatable; default: the module's POINTS)")
    p.add_argument("--variant", action="append", choices=sorted(VARIANTS),
                   help="problem variant(s) to solve (default: all; 'table' brings its finer and touch re-solves)")
    p.add_argument("--clearance-survey", type=int, metavar="N",
                   help="instead: the least swing-foot clearance of N random solved rows of the committed table")
    p.add_argument("--seed", type=int, default=1, help="seed of --clearance-survey's sample (default 1)")
    p.add_argument("--stored-files", action="store_true",
                   help="instead: the exact flow from the free-family gait files' transcriptions (FREE_FILES)")
    p.add_argument("--chain-from", metavar="KEY",
                   help="instead: continue the solved touch gait KEY of the .npz (e.g. 4.5_0.8_-4.3) to the --to points")
    p.add_argument("--to", action="append", type=parse_point, help="KMH,M,DEG of --chain-from (repeatable, in order)")
    p.add_argument("--clearance-margin", type=float, default=0.0,
                   help="with --chain-from: least swing-foot clearance (m) while the foot is ahead (default 0)")
    p.add_argument("--cap", type=float, default=60.0, help="wall-time cap of each IPOPT solve, s (default 60)")
    p.add_argument("--out", type=Path, default=Path("results/bench/gaits_exact.json"), help="output JSON")
    args = p.parse_args(argv)
    if not args.cap > 0:
        print("error: --cap must be > 0", file=sys.stderr)
        return 2
    command = "python -m bench.gaits_exact " + " ".join(argv if argv is not None else sys.argv[1:])

    found: dict = {}

    def save(rows):
        write_rows(args.out, command, rows)
        if found:
            save_store(args.out.with_suffix(".npz"), {**load_store(args.out.with_suffix(".npz")), **found})

    if args.clearance_survey:
        save(clearance_survey(args.clearance_survey, args.seed))
        return 0
    if args.stored_files:
        save(stored_files())
        return 0
    if args.chain_from:
        stored = load_store(args.out.with_suffix(".npz"))
        if args.chain_from not in stored or not args.to:
            print(f"error: --chain-from needs a stored touch gait ({sorted(stored)}) and --to points", file=sys.stderr)
            return 2
        chain(stored, args.chain_from, args.to, args.cap, save, args.clearance_margin)
        return 0
    run(args.point or POINTS, args.cap, save, found, tuple(args.variant or VARIANTS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
