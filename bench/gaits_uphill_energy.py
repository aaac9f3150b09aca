"""Why the Kneed Walker's thesis family needs negative gains uphill (issue 16 item 5),
with numbers: the energy each spring, damper, the toe-off impulse and the collisions put
into a stride (``bench.gaits_energy``), on optima whose stance-knee spring/damper and
torso damper may be negative (``bench.gaits_uphill.RELAXED``), and whether nonnegative
gains can walk there at all.

Parts (each writes its entry of results/bench/gaits_uphill_energy.json and the .md):

* ``optima``: the relaxed bent-contact chain of ``bench.gaits_uphill`` (5 km/h, 1.0 m,
  level, up to +4.3 deg, then shorter steps to 0.7 m; warm solves, 300 iterations and
  ``CAP_S`` s each) from the bent-contact optimum of an earlier table (``--seed-table``:
  the committed KW table no longer has a bent-contact gait; the one of commit 9b78ed0
  does, see ``--help``); the judged optima are stored in gaits_uphill_energy.npz.
* ``audit``: the energy audit of every stored optimum that the judge passes or whose
  stride re-simulates (the audit's own balance residual says whether it is exact).
* ``feasible``: the walker's own bounds (gains >= 0) with zero cost, from a stored
  relaxed optimum (gains clipped to their bounds): does a bent-contact gait with
  nonnegative gains exist at that point at all? If IPOPT finds one, the cost (4.9) is
  then minimised from it under the same bounds and the judge decides.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from bench.gaits_energy import audit_summary, energy_audit
from bench.gaits_uphill import RELAXED_CHAIN, _relaxed_solver, _request
from ocp.hybrid import build_step_nlp
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits.judge import judge
from problems.gaits.stored import read_table, stored_iterate, table_config
from problems.gaits.strategy import WARM_OPTIONS, CappedSolver, cached_solver, nlp_parameters

CAP_S = 60.0
PARTS = ("optima", "audit", "feasible")
FEASIBLE_POINTS = ((5.0, 1.0, 2.7), (5.0, 1.0, 3.2), (5.0, 1.0, 4.3), (5.0, 0.8, 4.3))
"""Points of the ``feasible`` part (km/h, m, deg): the last slope the bounded chain
reached (2.7: a check that the test finds what is known to exist) and beyond."""


def _key(point) -> str:
    return f"{point[0]:g}_{point[1]:g}_{point[2]:+g}"


def _seed(table_csv: Path, point) -> np.ndarray:
    table = read_table(table_csv)
    config = table_config(table, "kneed")
    row = next(k for k in range(len(table["status"]))
               if (table["speed_kmh"][k], table["step_length_m"][k], table["slope_deg"][k]) == point)
    found = stored_iterate(table_csv.with_suffix(".warm"), table, row, config)
    if found is None or found[0].knee_sequence != "bent-contact":
        raise SystemExit(f"error: {table_csv} has no bent-contact optimum at {point}")
    return found[1]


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
    w, duals = _seed(seed_table, seed_point), None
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
            store[_key(point)] = dict(w=solution.w, x0=x0, p=np.asarray(solution.values["P"]).ravel())
            _save_store(store_path, store)
            w, duals = solution.w, (solution.lam_g, solution.lam_x)
        rows.append(row)
        print(f"optima {point}: {solution.status}, {solution.iterations} it, cost {solution.cost:.5g}, "
              f"{row.get('judge', {}).get('status')}", file=sys.stderr, flush=True)
    return rows


def run_audit(store: dict) -> dict:
    out = {}
    for key, item in sorted(store.items()):
        speed, length, slope = (float(v) for v in key.split("_"))
        model = _request("bent-contact", (speed, length, slope)).build_model()
        try:
            out[key] = audit_summary(energy_audit(model, item["x0"], item["p"]))
        except RuntimeError as exc:   # NoHeelStrike is one
            out[key] = dict(error=str(exc))
    return out


def run_feasible(store: dict, points) -> list[dict]:
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    rows = []
    for point in points:
        if _key(point) not in store:
            rows.append(dict(point=list(point), skipped="no stored relaxed optimum"))
            continue
        request = _request("bent-contact", point)
        start = time.perf_counter()
        problem, costed = cached_solver(request, request.intervals, options)
        zero = dataclasses.replace(problem, torque_weights={}, impulse_weight=0.0, slope_parameter=True)
        nlp = build_step_nlp(zero)
        feasibility = CappedSolver(nlp, exact_derivatives(nlp), options)
        row = dict(point=list(point), build_s=time.perf_counter() - start)
        start = time.perf_counter()
        found = feasibility.solve(store[_key(point)]["w"], nlp_parameters(request), CAP_S)
        row.update(feasibility_status=found.status, feasibility_iterations=found.iterations,
                   feasibility_s=time.perf_counter() - start, feasibility_violation=found.constraint_violation)
        if found.success:
            start = time.perf_counter()
            solution = costed.solve(found.w, nlp_parameters(request), CAP_S)
            row.update(cost_status=solution.status, cost_iterations=solution.iterations,
                       cost_s=time.perf_counter() - start, cost=solution.cost,
                       controls=dict(zip(request.build_model().control_names,
                                         map(float, np.asarray(solution.values["P"]).ravel()))))
            if solution.success:
                row["judge"] = _gait_fields(request, problem, solution)[0]
        rows.append(row)
        print(f"feasible {point}: {row}", file=sys.stderr, flush=True)
    return rows


def _load_store(path: Path) -> dict:
    if not path.exists():
        return {}
    data = np.load(path)
    store: dict = {}
    for name in data.files:
        key, field = name.rsplit("/", 1)
        store.setdefault(key, {})[field] = data[name]
    return store


def _save_store(path: Path, store: dict) -> None:
    flat = {f"{key}/{field}": value for key, item in store.items() for field, value in item.items()}
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **flat)


def markdown(report: dict) -> str:
    lines = ["# Kneed Walker uphill: where a stride's energy comes from", "",
             "`python -m bench.gaits_uphill_energy` (see its docstring). Energies in J/kg per step (positive: put in).",
             ""]
    audit = report.get("audit", {})
    if audit:
        terms = next(iter(a["totals"] for a in audit.values() if "totals" in a), {})
        lines += ["## Energy audit of the relaxed-bounds optima", "",
                  "| km/h_m_deg | judge | " + " | ".join(terms) + " | impulse | collision | knee strikes | climb |"
                  " residual |", "|---" * (len(terms) + 7) + "|"]
        judged = {_key(r["point"]): r.get("judge", {}).get("status", "-") for r in report.get("optima", [])
                  if "point" in r}
        for key, a in audit.items():
            if "totals" not in a:
                lines.append(f"| {key} | {judged.get(key, '-')} | {a.get('error')} |")
                continue
            lines.append(f"| {key} | {judged.get(key, '-')} | " + " | ".join(f"{v:.4f}" for v in a["totals"].values())
                         + f" | {a['impulse']:.4f} | {a['collision']:.4f} | {a['limit_strikes']:.4f} | "
                           f"{a['climb']:.4f} | {a['residual']:.1e} |")
        lines.append("")
    for row in report.get("feasible", []):
        lines.append(f"- feasible {row['point']}: " + ", ".join(f"{k} {v}" for k, v in row.items() if k != "point"))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_uphill_energy", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--part", action="append", choices=PARTS, help="part(s) to run, in order (default: all)")
    p.add_argument("--seed-table", type=Path, default=Path("/tmp/gnlp/seed/table.csv"),
                   help="table.csv (with its table.warm) holding the bent-contact optimum at 5 km/h, 1.0 m, level, "
                        "e.g. commit 9b78ed0's results/gaits/kneed (git show / git ls-tree into a directory)")
    p.add_argument("--budget", type=float, default=360.0,
                   help="no step of the optima chain starts after this many seconds (default 360)")
    p.add_argument("--out", type=Path, default=Path("results/bench"), help="output directory (default results/bench)")
    args = p.parse_args(argv)
    path = args.out / "gaits_uphill_energy.json"
    store_path = args.out / "gaits_uphill_energy.npz"
    report = json.loads(path.read_text()) if path.exists() else {}
    store = _load_store(store_path)
    for part in args.part or PARTS:
        if part == "optima":
            if not args.seed_table.exists():
                print(f"error: seed table {args.seed_table} not found", file=sys.stderr)
                return 2
            args.out.mkdir(parents=True, exist_ok=True)
            report["optima"] = run_optima(args.seed_table, store, store_path, args.budget)
        elif part == "audit":
            report["audit"] = run_audit(store)
        else:
            report["feasible"] = run_feasible(store, FEASIBLE_POINTS)
        report.setdefault("loadavg", {})[part] = os.getloadavg()
        args.out.mkdir(parents=True, exist_ok=True)
        for target, text in ((path, json.dumps(report, indent=1) + "\n"), (path.with_suffix(".md"), markdown(report))):
            with atomic_path(target) as tmp:
                tmp.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
