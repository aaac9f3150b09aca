"""The Kneed Walker's swing-lock knee sequences at +4.3 deg uphill (issue 16 items 2 and 5):
heel strike on a bent swing knee that was locked mid-swing and released before contact
(``problems.gaits.swing_lock``), under the walker's bounds (``committed``: kK1, dK1,
dTo >= 0) and with ``bench.gaits_uphill.RELAXED`` (``relaxed``: those may be negative).

Starts (Radau-5 on 54 intervals, the table's mesh; warm solves with ``WARM_OPTIONS``, at
most ``--max-iter`` IPOPT iterations (300) and ``--cap`` s each, one slope-parametric NLP per sequence and
bounds, built once):

* ``relaxed``: from the stored relaxed bent-contact optimum at the point
  (results/bench/gaits_uphill_energy.npz), else from this run's relaxed optimum of the
  sequence at the nearest point solved before (its iterate and multipliers);
* ``committed``: from this run's relaxed optimum of the sequence at the point (gains
  clipped to the bounds), else from the stored relaxed bent-contact optimum (clipped);
* either, where neither exists: the committed KW table's optimum at the point, else at
  the same speed and step length on the steepest slope it solved below (results/gaits/kneed:
  strike-release or bent-contact), resequenced; else this run's optimum of
  the sequence and bounds at the nearest point solved before.

Per point: IPOPT status, iterations, cost, the judge's verdict (``problems.gaits.judge``:
re-simulation within 1e-4, targets), knee bend at contact, lean, stance-knee gains, max
|Floquet multiplier|, the controls on a bound with their multipliers and, per constraint
kind, the largest inequality multiplier (what the optimum is pressed against). Solved
optima are kept in results/bench/gaits_swing_lock.npz (iterate, x0, controls).

``python -m bench.gaits_swing_lock [--bounds relaxed|committed ...] [--point KMH,M,DEG ...]
[--sequence NAME ...]`` writes results/bench/gaits_swing_lock.json and .md (rows of other
runs are kept; a point's row is replaced by its rerun).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from bench.gaits_uphill import RELAXED, TABLE, _relaxed_solver, _request, _seed_from
from bench.gaits_uphill import _binding as _uphill_binding
from bench.gaits_uphill_energy import load_store, parse_point, save_store
from bench.gaits_uphill_energy_report import point_key
from ocp.hybrid import build_step_nlp, step_layout
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits.judge import judge
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table
from problems.gaits.strategy import WARM_OPTIONS, CappedSolver, nlp_parameters
from bench.gaits_swing_lock_report import markdown
from problems.gaits.swing_lock import SWING_LOCK_SEQUENCES, lock_fractions, resequenced, swing_lock_problem

POINTS = ((5.0, 0.7, 4.3), (5.0, 0.8, 4.3), (5.0, 0.6, 4.3), (4.5, 0.7, 4.3))
BOUNDS = ("relaxed", "committed")
STORE = "gaits_uphill_energy.npz"
"""The relaxed bent-contact optima (``bench.gaits_uphill_energy --part optima``)."""
OWN_STORE = "gaits_swing_lock.npz"


def _bounds(name: str) -> dict:
    return dict(RELAXED) if name == "relaxed" else {}


def _build(sequence: str, bounds: str, options: SolverOptions):
    """(problem, solver, constraint kinds) of ``sequence`` under ``bounds`` at 5 km/h 0.7 m
    (targets and slope are NLP parameters)."""
    request = _request("bent-contact", POINTS[0])
    problem = swing_lock_problem(request, request.intervals, sequence, control_bounds=_bounds(bounds))
    kinds: list[str] = []
    nlp = build_step_nlp(problem, kinds)
    return problem, CappedSolver(nlp, exact_derivatives(nlp), options), kinds


def _clipped(problem, w: np.ndarray) -> np.ndarray:
    layout = step_layout(problem)
    values = layout.unpack(w)
    lo, hi = (np.array([problem.control_bounds[c][k] for c in problem.model.control_names]) for k in (0, 1))
    values["P"] = np.clip(np.asarray(values["P"]).ravel(), lo, hi)[None, :]
    return layout.pack(values)


def _start(sequence, bounds, point, problem, own, stored, chain: bool = False, from_table: bool = False):
    """(iterate, multipliers or None, label) of the start at ``point``, or None;
    ``chain``: this run's optimum of the sequence and bounds at the nearest point first;
    ``from_table``: only the committed table's optimum (``_table_start``)."""
    key = point_key(point)
    if from_table:
        return _table_start(sequence, bounds, point, problem)
    if chain:
        nearest = _nearest_own(sequence, bounds, point, own)
        if nearest is not None:
            return nearest
    if bounds == "committed" and f"{sequence}/relaxed/{key}" in own:
        return _clipped(problem, own[f"{sequence}/relaxed/{key}"]["w"]), None, f"own relaxed optimum at {key}, clipped"
    if f"{key}/w" in stored:
        source_request = _request("bent-contact", point)
        source = dataclasses.replace(step_problem(source_request, source_request.build_model(),
                                                  source_request.intervals),
                                     control_bounds={**problem.control_bounds, **RELAXED}, slope_parameter=True)
        values = step_layout(source).unpack(stored[f"{key}/w"])
        fractions = lock_fractions(source, values, sequence)
        w = step_layout(problem).pack(resequenced(source, values, problem, fractions))
        label = f"stored relaxed bent-contact optimum at {key} resequenced ({', '.join(f'{f:.2f}' for f in fractions)})"
        if bounds == "committed":
            return _clipped(problem, w), None, label + ", clipped"
        return w, None, label
    table = _table_start(sequence, bounds, point, problem)
    if table is not None:
        return table
    return _nearest_own(sequence, bounds, point, own)


def _nearest_own(sequence, bounds, point, own):
    done = [k for k in own if k.startswith(f"{sequence}/{bounds}/") and k.rsplit("/", 1)[1] != point_key(point)]
    if not done:
        return None
    nearest = min(done, key=lambda k: _distance(point, k.rsplit("/", 1)[1]))
    item = own[nearest]
    return item["w"], (item["lam_g"], item["lam_x"]), f"own {bounds} optimum at {nearest.rsplit('/', 1)[1]}"


def _table_start(sequence, bounds, point, problem):
    """(iterate, None, label) from the committed KW table's optimum at ``point`` or below
    it in slope (``_table_optimum``; strike-release or bent-contact, the row's)
    resequenced (gains clipped for ``committed``), or None if it has none."""
    found = _table_optimum(point)
    if found is None:
        return None
    family, source_point, w_source = found
    source_request = _request(family, source_point)
    source = step_problem(source_request, source_request.build_model(), source_request.intervals)
    if step_layout(source).size != w_source.size:     # the point's search ended on a refined mesh
        return None
    values = step_layout(source).unpack(w_source)
    fractions = lock_fractions(source, values, sequence)
    w = step_layout(problem).pack(resequenced(source, values, problem, fractions))
    label = f"committed table's {family} optimum at {point_key(source_point)} resequenced"
    return (_clipped(problem, w) if bounds == "committed" else w), None, label


def _table_optimum(point):
    """(knee sequence, point, iterate) of the committed KW table's solved row at ``point``,
    else at the same speed and step length on the steepest solved slope below it; None if
    there is none."""
    table = read_table(TABLE)
    rows = [k for k in range(len(table["status"])) if table["status"][k] == "solved"
            and (table["speed_kmh"][k], table["step_length_m"][k]) == point[:2] and table["slope_deg"][k] <= point[2]]
    if not rows:
        return None
    k = max(rows, key=lambda r: table["slope_deg"][r])
    source_point = (float(table["speed_kmh"][k]), float(table["step_length_m"][k]), float(table["slope_deg"][k]))
    family = str(table["knee_sequence"][k])
    return family, source_point, _seed_from(TABLE, family, source_point)


def _distance(point, key: str) -> float:
    other = [float(v) for v in key.split("_")]
    return abs(other[0] - point[0]) / 0.5 + abs(other[1] - point[1]) / 0.1 + abs(other[2] - point[2]) / 1.0


def _binding(problem, solver, kinds, solution, parameters) -> dict:
    """Controls on a bound (value, side, |multiplier|) and per constraint kind the largest
    inequality multiplier and violation."""
    nlp = solver.nlp
    g = np.asarray(ca.Function("g", [nlp.w, nlp.parameters], [nlp.g])(solution.w, parameters)).ravel()
    lbg, ubg = np.asarray(nlp.lbg), np.asarray(nlp.ubg)
    violation = np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0)
    lam = np.abs(solution.lam_g)
    kinds_arr = np.array(kinds)
    per_kind = {}
    for kind in dict.fromkeys(kinds):
        rows = kinds_arr == kind
        inequality = rows & (lbg != ubg)
        per_kind[kind] = dict(max_multiplier=float(lam[inequality].max()) if inequality.any() else None,
                              max_violation=float(violation[rows].max()))
    names = problem.model.control_names
    P = np.asarray(solution.values["P"]).ravel()
    lam_P = nlp.layout.unpack(solution.lam_x)["P"].ravel()
    at = {}
    for n, p, q in zip(names, P, lam_P):
        lo, hi = problem.control_bounds[n]
        for side, bound in (("lower", lo), ("upper", hi)):
            if abs(p - bound) <= 1e-6 * max(1.0, abs(bound)) and lo != hi:
                at[n] = dict(value=float(p), bound=side, multiplier=float(abs(q)))
    return dict(controls_at_bounds=at, constraints=per_kind)


def _verdict(point, problem, solution) -> dict:
    request = _request("bent-contact", point)
    gait = judge(request, request.build_model(), problem, solution)
    x = gait.states
    out = dict(status=gait.status, reason=gait.reason, transcription_error=gait.transcription_error,
               resim_error=gait.resim_error, knee_at_contact_deg=float(np.degrees(x[-1, 3] - x[-1, 4])),
               torso_lean_deg=float(-(np.degrees(np.mean(x[:, 0])) + point[2])),
               max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None)
    phase_times = [float(np.asarray(solution.values[f"T{i}"]).squeeze()) for i in range(len(problem.phases))]
    out["phase_durations_s"] = phase_times
    return out, gait.x0


def run(sequences, bounds_list, points, cap_s: float, out: Path, deadline: float, max_iter: int = 300,
        chain: bool = False, from_table: bool = False) -> list[dict]:
    """The rows of each sequence, bounds and point (``chain``: a ladder, each point after the
    first from the last solved one, stopping at the first that does not converge;
    ``from_table``: the first point (every point without ``chain``) from the table)."""
    stored = dict(np.load(out / STORE)) if (out / STORE).exists() else {}
    own = load_store(out / OWN_STORE)
    options = SolverOptions(max_iter=max_iter, extra=dict(WARM_OPTIONS))
    rows = []
    for sequence in sequences:
        for bounds in bounds_list:
            if time.time() > deadline:
                break
            begin = time.perf_counter()
            problem, solver, kinds = _build(sequence, bounds, options)
            build_s = time.perf_counter() - begin
            for k, point in enumerate(points):
                row = dict(sequence=sequence, bounds=bounds, point=list(point), build_s=build_s)
                # a ladder's first step from its own start, every later one from the last solved step
                start = _start(sequence, bounds, point, problem, own, stored, chain and k > 0,
                               from_table and (not chain or k == 0))
                remaining = deadline - time.time()
                if start is None or remaining < 10:
                    row["skipped"] = "no start" if start is None else "the job's time ran out"
                    rows.append(row)
                    continue
                w, duals, row["start"] = start
                request = _request("bent-contact", point)
                parameters = nlp_parameters(request)
                began = time.perf_counter()
                solution = solver.solve(w, parameters, min(cap_s, remaining - 5), duals)
                row.update(ipopt_status=solution.status, iterations=solution.iterations,
                           solve_s=time.perf_counter() - began, cost=solution.cost,
                           constraint_violation=solution.constraint_violation,
                           controls=dict(zip(problem.model.control_names,
                                             map(float, np.asarray(solution.values["P"]).ravel()))))
                row.update(_binding(problem, solver, kinds, solution, parameters))
                if solution.success:
                    row["judge"], x0 = _verdict(point, problem, solution)
                    own[f"{sequence}/{bounds}/{point_key(point)}"] = dict(
                        w=solution.w, lam_g=solution.lam_g, lam_x=solution.lam_x, x0=x0,
                        p=np.asarray(solution.values["P"]).ravel())
                    save_store(out / OWN_STORE, own)
                rows.append(row)
                print(f"{sequence} {bounds} {point}: {solution.status}, {solution.iterations} it, cost "
                      f"{solution.cost:.5g}, {row.get('judge', {}).get('status')} "
                      f"{row.get('judge', {}).get('reason', '')}", file=sys.stderr, flush=True)
                if chain and not solution.success:
                    break
    return rows


def relaxed_kkt(out: Path, cap_s: float = 25.0) -> dict:
    """What the relaxed bent-contact optima at +4.3 deg are pressed against: each stored
    optimum (``STORE``) re-solved warm from its iterate to its KKT point on the relaxed NLP
    (a point with none: solved warm from the stored optimum at the nearest point, with its
    multipliers), then per constraint kind the largest inequality multiplier and its active
    rows, the controls on a bound, and the gains the bounds forbid
    (``bench.gaits_uphill._binding``)."""
    stored = dict(np.load(out / STORE))
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    _, solver = _relaxed_solver(_request("bent-contact", POINTS[0]), options)
    found, duals = {}, {}
    for point in sorted(POINTS, key=lambda q: f"{point_key(q)}/w" not in stored):
        key = point_key(point)
        start, start_key = stored.get(f"{key}/w"), key
        if start is None:
            near = [k for k in found if "skipped" not in found[k] and found[k]["ipopt_status"].startswith("Solve")]
            if not near:
                found[key] = dict(skipped="no stored relaxed optimum, none solved near it")
                continue
            start_key = min(near, key=lambda k: _distance(point, k))
            start = found[start_key]["w"]
        request = _request("bent-contact", point)
        solution = solver.solve(start, nlp_parameters(request), cap_s,
                                duals.get(start_key) if start_key != key else None)
        binding = _uphill_binding(request, solution, RELAXED)
        top = sorted(((v["max_multiplier"] or 0.0, k, v["active"]) for k, v in binding["constraints"].items()),
                     reverse=True)[:4]
        duals[key] = (solution.lam_g, solution.lam_x)
        found[key] = dict(start=f"stored optimum at {start_key}" if start_key == key else
                          f"this part's optimum at {start_key} (with multipliers)", w=solution.w,
                          ipopt_status=solution.status, iterations=solution.iterations, cost=solution.cost,
                          largest_multipliers=[dict(kind=k, multiplier=m, active_rows=a) for m, k, a in top],
                          controls_at_bounds=binding["controls_at_bounds"],
                          gains={n: binding["controls"][n] for n in ("kK1", "dK1", "dTo", "kTo", "phi0To", "iota")})
    for item in found.values():
        item.pop("w", None)
    return found


def _ladder(text: str) -> list[tuple[float, float, float]]:
    try:
        kmh, m, first, last, step = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a ladder is KMH,M,FROM,TO,STEP, got {text!r}") from None
    if step <= 0 or last < first:
        raise argparse.ArgumentTypeError(f"a ladder needs FROM <= TO and STEP > 0, got {text!r}")
    slopes = np.append(np.arange(first, last, step), last)
    return [(kmh, m, round(float(d), 4)) for d in slopes]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_swing_lock", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sequence", action="append", choices=sorted(SWING_LOCK_SEQUENCES),
                   help="swing-lock knee sequence(s) (default: all)")
    p.add_argument("--bounds", action="append", choices=BOUNDS, help="bounds, in order (default: relaxed, committed)")
    p.add_argument("--point", action="append", type=parse_point, help="point KMH,M,DEG (repeatable; default: POINTS)")
    p.add_argument("--ladder", type=_ladder, metavar="KMH,M,FROM,TO,STEP",
                   help="instead of --point: a slope ladder at KMH km/h, M m from FROM to TO deg in steps of STEP deg, "
                        "each step warm from the last solved one (its iterate and multipliers), the first from the "
                        "committed table's strike-release optimum there; stops at the first step not converged")
    p.add_argument("--from-table", action="store_true",
                   help="start every point from the committed KW table's optimum there or on the steepest slope it "
                        "solved below (strike-release or bent-contact), resequenced")
    p.add_argument("--kkt", action="store_true",
                   help="only the multipliers of the stored relaxed bent-contact optima at the POINTS (relaxed_kkt)")
    p.add_argument("--cap", type=float, default=60.0, help="wall-time cap of one IPOPT solve, s (default 60)")
    p.add_argument("--max-iter", type=int, default=300, help="IPOPT iteration cap of one solve (default 300)")
    p.add_argument("--budget", type=float, default=440.0,
                   help="the run stops starting solves after this many seconds (default 440)")
    p.add_argument("--out", type=Path, default=Path("results/bench"), help="output directory (default results/bench)")
    args = p.parse_args(argv)
    if not args.out.is_dir():
        print(f"error: output directory {args.out} not found", file=sys.stderr)
        return 2
    path = args.out / "gaits_swing_lock.json"
    old = json.loads(path.read_text()) if path.exists() else {}
    if args.kkt:
        report = {**old, "relaxed_kkt": relaxed_kkt(args.out)}
        with atomic_path(path) as tmp:
            Path(tmp).write_text(json.dumps(report, indent=1))
        with atomic_path(args.out / "gaits_swing_lock.md") as tmp:
            Path(tmp).write_text(markdown(report.get("rows", []), " && ".join(report.get("commands", [])),
                                          report["relaxed_kkt"]))
        return 0
    deadline = time.time() + args.budget
    if args.ladder and args.point:
        print("error: --ladder and --point exclude each other", file=sys.stderr)
        return 2
    rows = run(args.sequence or sorted(SWING_LOCK_SEQUENCES), args.bounds or list(BOUNDS),
               args.ladder or args.point or list(POINTS), args.cap, args.out, deadline, args.max_iter,
               chain=bool(args.ladder), from_table=args.from_table)
    fresh = {(r["sequence"], r["bounds"], tuple(r["point"])) for r in rows}
    kept = [r for r in old.get("rows", []) if (r["sequence"], r["bounds"], tuple(r["point"])) not in fresh] + rows
    command = "python -m bench.gaits_swing_lock " + " ".join(argv if argv is not None else sys.argv[1:])
    commands = [c for c in old.get("commands", []) if c != command.strip()] + [command.strip()]
    report = {**old, "rows": kept, "commands": commands, "load_average": os.getloadavg()}
    with atomic_path(path) as tmp:
        Path(tmp).write_text(json.dumps(report, indent=1))
    with atomic_path(args.out / "gaits_swing_lock.md") as tmp:
        Path(tmp).write_text(markdown(kept, " && ".join(commands), report.get("relaxed_kkt")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
