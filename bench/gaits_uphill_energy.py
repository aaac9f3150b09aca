"""Why the Kneed Walker's thesis family needs negative gains uphill (issue 16 item 5),
with numbers: the energy each spring, damper, the toe-off impulse and the collisions put
into a stride (``bench.gaits_energy``), on optima whose stance-knee spring/damper and
torso damper may be negative (``bench.gaits_uphill.RELAXED``), and whether nonnegative
gains can walk there at all.

Parts (each writes its entry of results/bench/gaits_uphill_energy.json and the .md):

* ``optima``: the relaxed bent-contact chain of ``bench.gaits_uphill`` (5 km/h, 1.0 m,
  level, up to +4.3 deg, then shorter steps to 0.7 m; warm solves, 300 iterations and
  ``CAP_S`` s each) from the bent-contact optimum of an earlier table (the committed KW
  table no longer has a bent-contact gait; the one of commit 9b78ed0 does, extracted with
  git, ``--seed-commit``/``--seed-table``); the judged optima are stored in
  gaits_uphill_energy.npz.
* ``audit``: per stored optimum the energy budget of its transcribed step
  (``bench.gaits_energy.transcription_audit``: the optimum's own motion, per phase),
  where its swing foot touches the ground, and the budget of the stride simulated from
  its x0 (the same motion only where the judge passes it).
* ``table``: the energy budget of every solved gait of the committed KW table
  (``bench.gaits_energy_table.TABLE``, its stored transcriptions; gains >= 0), medians per slope: where the
  energy of the climb comes from while the bounds hold.
* ``free``: the same budget of the committed ``free``-family gaits (knees never locked;
  ``results/gaits/kneed_free/gait_slope_*.h5``, simulated strides: they re-simulate).
* ``bounded``: strike-release under the walker's bounds from the committed table's
  5 km/h 0.7 m +2.15 deg optimum (and multipliers) to +2.7 deg: each optimum's energy
  budget and verdict.
* ``feasible``: the walker's own bounds (gains >= 0) with zero cost, from a stored
  relaxed optimum (gains clipped to their bounds): does a bent-contact gait with
  nonnegative gains exist at that point at all? If IPOPT finds one, the cost (4.9) is
  then minimised from it under the same bounds and the judge decides. The same with the
  problem variants of ``VARIANTS`` (``--variant``, ``--point``).

Run the heavy parts one at a time in the heavy slot (``optima`` about 4 min, ``feasible``
about 1-2 min per point and variant at load 5); ``audit``, ``table`` (about 45 s),
``free`` and ``bounded`` (about 40 s) are interactive-sized. Committed results: every part
but the variants ``bounds-clearance-when-armed`` and ``bounds-unlocked-margin`` (not run).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.gaits_energy import audit_summary, energy_audit, transcription_audit
from bench.gaits_uphill import RELAXED, RELAXED_CHAIN, SEED_COMMIT, _relaxed_solver, _request, _seed_from, table_at
from ocp.hybrid import build_step_nlp, step_layout
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import SolverOptions
from bench.gaits_energy_table import run_bounded, run_free, run_table
from bench.gaits_uphill_energy_report import markdown, point_key
from problems.common.atomic import atomic_path
from problems.gaits.judge import judge
from problems.gaits.step import step_problem
from problems.gaits.strategy import WARM_OPTIONS, CappedSolver, nlp_parameters

CAP_S = 60.0
PARTS = ("optima", "audit", "feasible", "table", "free", "bounded")
FEASIBLE_POINTS = ((5.0, 1.0, 2.7), (5.0, 1.0, 3.2), (5.0, 1.0, 4.3), (5.0, 0.8, 4.3))
"""Points of the ``feasible`` part (km/h, m, deg): the last slope the bounded chain
reached (2.7: a check that the test finds what is known to exist) and beyond."""


def _gait_fields(request, problem, solution) -> dict:
    model = request.build_model()
    gait = judge(request, model, problem, solution)
    x = gait.states
    return dict(status=gait.status, reason=gait.reason, transcription_error=gait.transcription_error,
                knee_at_contact_deg=float(np.degrees(x[-1, 3] - x[-1, 4])),
                torso_lean_deg=float(-(np.degrees(np.mean(x[:, 0])) + request.slope_deg)),
                max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None), gait.x0


def run_optima(seed_table: Path, store: dict, store_path: Path, budget_s: float) -> list[dict]:
    """The relaxed chain; each judged optimum is saved at once (a job stopped by its timeout
    keeps what it found); no step starts after ``budget_s`` s."""
    sequence, seed_point, steps = RELAXED_CHAIN
    begin = time.perf_counter()
    w, duals = _seed_from(seed_table, sequence, seed_point), None
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    start = time.perf_counter()
    problem, solver = _relaxed_solver(_request(sequence, seed_point), options)
    rows = [dict(build_s=time.perf_counter() - start)]
    for point in [seed_point] + steps:
        if time.perf_counter() - begin > budget_s:
            rows.append(dict(point=list(point), skipped=f"the part's budget of {budget_s:g} s was spent"))
            continue
        request = _request(sequence, point)
        start = time.perf_counter()
        solution = solver.solve(w, nlp_parameters(request), CAP_S, duals)
        row = dict(point=list(point), ipopt_status=solution.status, iterations=solution.iterations,
                   wall_s=time.perf_counter() - start, cost=solution.cost,
                   controls=dict(zip(request.build_model().control_names,
                                     map(float, np.asarray(solution.values["P"]).ravel()))))
        if solution.success:
            fields, x0 = _gait_fields(request, problem, solution)
            row["judge"] = fields
            store[point_key(point)] = dict(w=solution.w, x0=x0, p=np.asarray(solution.values["P"]).ravel())
            save_store(store_path, store)
            w, duals = solution.w, (solution.lam_g, solution.lam_x)
        rows.append(row)
        print(f"optima {point}: {solution.status}, {solution.iterations} it, cost {solution.cost:.5g}, "
              f"{row.get('judge', {}).get('status')}", file=sys.stderr, flush=True)
    return rows


def _clearance_contacts(point, w: np.ndarray, tol: float = 1e-6) -> dict:
    """Where the transcription's swing foot touches the ground (height <= ``tol`` m) at an
    interior point: how many such points, and how many of them with the foot behind the
    stance foot (guard not armed: the simulator would let it pass below)."""
    request = _request("bent-contact", point)
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    values = step_layout(problem).unpack(w)
    X = np.vstack([values[f"X{i}"] for i in range(len(problem.phases))])[1:-1]
    height, armed = (np.asarray(v).ravel() for v in model.heel_strike.map(X.shape[0])(X.T))
    touching = height <= tol
    return dict(touching=int(touching.sum()), touching_behind=int((touching & (armed <= 0)).sum()),
                min_height_m=float(height.min()))


def run_audit(store: dict) -> dict:
    """Per stored optimum: the energy budget of its transcribed step (phases: the knee
    sequence's), where its swing foot touches the ground, and the budget of the simulated
    stride from its x0 with its controls (the same motion only if the stride's
    ``periodicity`` is small: the judge's verdict)."""
    out = {}
    for key, item in sorted(store.items()):
        point = tuple(float(v) for v in key.split("_"))
        request = _request("bent-contact", point)
        model = request.build_model()
        problem = step_problem(request, model, request.intervals)
        entry = dict(transcription=transcription_audit(model, problem, step_layout(problem).unpack(item["w"])),
                     clearance=_clearance_contacts(point, item["w"]))
        try:
            entry["simulated"] = audit_summary(energy_audit(model, item["x0"], item["p"]))
        except RuntimeError as exc:   # NoHeelStrike is one
            entry["simulated"] = dict(error=str(exc))
        out[key] = entry
    return out


VARIANTS = {
    "bounds": {},
    "bounds-clearance-when-armed": {"clearance": "when_armed"},
    "bounds-unlocked-margin": {"unlocked_margin": True},
    "relaxed-unlocked-margin": {"unlocked_margin": True, "relaxed": True, "direct": True},
}
"""Problems of the ``feasible`` part: the walker's own (bounds: gains >= 0); the same with
the swing foot allowed below the ground while it is behind the stance foot (the
simulator, as the thesis's contact detection, only stops at a ground crossing ahead of
the stance foot; the Kneed Walker's NLP asks for clearance at every interior point); the
same with the limit margin on the swing knee that bent-contact never locks
(``ocp.hybrid.StepProblem.unlocked_margin``: its optima graze that limit at the legs'
passing); and that margin with the relaxed bounds (``bench.gaits_uphill.RELAXED``),
solved directly with the cost from the stored optimum (``direct``: no zero-cost stage)."""


def _variant_solvers(request, changes: dict, options: SolverOptions):
    """(costed problem, zero-cost solver or None for a ``direct`` variant, costed solver) of
    a problem variant; its NLP is slope- and target-parametric, so one build serves every
    point."""
    changes = dict(changes)
    relaxed, direct = changes.pop("relaxed", False), changes.pop("direct", False)
    base = dataclasses.replace(step_problem(request, request.build_model(), request.intervals),
                               slope_parameter=True, **changes)
    if relaxed:
        base = dataclasses.replace(base, control_bounds={**base.control_bounds, **RELAXED})
    problems = (base,) if direct else (dataclasses.replace(base, torque_weights={}, impulse_weight=0.0), base)
    solvers = []
    for problem in problems:
        nlp = build_step_nlp(problem)
        solvers.append(CappedSolver(nlp, exact_derivatives(nlp), options))
    return base, (None if direct else solvers[0]), solvers[-1]


def run_feasible(store: dict, points, variants=VARIANTS, save=None) -> list[dict]:
    """The ``feasible`` part's rows (``save(rows)`` after each, so a job stopped by its
    timeout keeps them)."""
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    rows = []
    for name, changes in variants.items():
        built = None
        for point in points:
            if point_key(point) not in store:
                rows.append(dict(variant=name, point=list(point), skipped="no stored relaxed optimum"))
                continue
            request = _request("bent-contact", point)
            row = dict(variant=name, point=list(point))
            if built is None:
                start = time.perf_counter()
                built = _variant_solvers(request, changes, options)
                row["build_s"] = time.perf_counter() - start
            problem, feasibility, costed = built
            start_w = store[point_key(point)]["w"]
            if feasibility is not None:
                start = time.perf_counter()
                found = feasibility.solve(start_w, nlp_parameters(request), CAP_S)
                row.update(feasibility_status=found.status, feasibility_iterations=found.iterations,
                           feasibility_s=time.perf_counter() - start,
                           feasibility_violation=found.constraint_violation)
                start_w = found.w if found.success else None
            if start_w is not None:
                start = time.perf_counter()
                solution = costed.solve(start_w, nlp_parameters(request), CAP_S)
                row.update(cost_status=solution.status, cost_iterations=solution.iterations,
                           cost_s=time.perf_counter() - start, cost=solution.cost,
                           controls=dict(zip(request.build_model().control_names,
                                             map(float, np.asarray(solution.values["P"]).ravel()))))
                if solution.success:
                    row["judge"] = _gait_fields(request, problem, solution)[0]
            rows.append(row)
            print(f"feasible {row}", file=sys.stderr, flush=True)
            if save is not None:
                save(rows)
    return rows


def load_store(path: Path) -> dict:
    """The solver-state store at ``path`` (an .npz of ``"key/field"`` arrays) as {key: {field: array}};
    {} if there is none yet."""
    if not path.exists():
        return {}
    data = np.load(path)
    store: dict = {}
    for name in data.files:
        key, field = name.rsplit("/", 1)
        store.setdefault(key, {})[field] = data[name]
    return store


def save_store(path: Path, store: dict) -> None:
    """Write ``store`` ({key: {field: array}}) atomically as the .npz that :func:`load_store` reads."""
    flat = {f"{key}/{field}": value for key, item in store.items() for field, value in item.items()}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **flat)


def parse_point(text: str) -> tuple[float, float, float]:
    """argparse type of a grid point ``KMH,M,DEG``: (speed km/h, step length m, slope deg)."""
    try:
        speed, length, slope = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a point is KMH,M,DEG, got {text!r}") from None
    return speed, length, slope


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_uphill_energy", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--part", action="append", choices=PARTS, help="part(s) to run, in order (default: all)")
    p.add_argument("--seed-table", type=Path,
                   help="table.csv (with its table.warm) holding the bent-contact optimum at 5 km/h, 1.0 m, level "
                        "(default: the KW table of --seed-commit, extracted with git into a temporary directory)")
    p.add_argument("--seed-commit", default=SEED_COMMIT,
                   help=f"commit whose results/gaits/kneed table seeds the optima chain (default {SEED_COMMIT}: the "
                        "last committed table with a bent-contact gait at 5 km/h, 1.0 m, level)")
    p.add_argument("--budget", type=float, default=360.0,
                   help="no step of the optima chain starts after this many seconds (default 360)")
    p.add_argument("--variant", action="append", choices=sorted(VARIANTS),
                   help="problem variant(s) of the feasible part (default: all)")
    p.add_argument("--point", action="append", type=parse_point,
                   help="point KMH,M,DEG of the feasible part (repeatable; default: FEASIBLE_POINTS)")
    p.add_argument("--out", type=Path, default=Path("results/bench"), help="output directory (default results/bench)")
    args = p.parse_args(argv)
    path = args.out / "gaits_uphill_energy.json"
    store_path = args.out / "gaits_uphill_energy.npz"
    report = json.loads(path.read_text()) if path.exists() else {}
    store = load_store(store_path)
    for part in args.part or PARTS:
        if part == "optima":
            if args.seed_table is not None and not args.seed_table.exists():
                print(f"error: seed table {args.seed_table} not found", file=sys.stderr)
                return 2
            with tempfile.TemporaryDirectory() as tmp:
                try:
                    seed = args.seed_table or table_at(args.seed_commit, Path(tmp))
                except subprocess.CalledProcessError:
                    print(f"error: no KW table at commit {args.seed_commit}", file=sys.stderr)
                    return 2
                report["optima"] = run_optima(seed, store, store_path, args.budget)
        elif part == "bounded":
            report["bounded"] = run_bounded()
        elif part == "free":
            report["free"] = run_free()
        elif part == "table":
            report["table"] = run_table()
        elif part == "audit":
            report["audit"] = run_audit(store)
        else:
            variants = {v: VARIANTS[v] for v in args.variant} if args.variant else VARIANTS
            kept = list(report.get("feasible", []))

            def save(rows, kept=kept):
                done = {(r["variant"], tuple(r["point"])) for r in rows}
                report["feasible"] = [r for r in kept if (r["variant"], tuple(r["point"])) not in done] + rows
                _write(path, report)

            save(run_feasible(store, args.point or FEASIBLE_POINTS, variants, save))
        report.setdefault("loadavg", {})[part] = os.getloadavg()
        _write(path, report)
    return 0


def _write(path: Path, report: dict) -> None:
    for target, text in ((path, json.dumps(report, indent=1) + "\n"), (path.with_suffix(".md"), markdown(report))):
        with atomic_path(target) as tmp:
            tmp.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
