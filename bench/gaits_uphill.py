"""Why no Kneed Walker gait of the thesis family is found at +4.3 deg uphill (issue 16
item 2): warm continuation of the committed table's optima towards the uphill point in
small slope and step-length steps, with what binds at each step.

Chains (Radau-5 on 54 intervals, as the table; each step a warm solve from the previous
optimum and its multipliers, at most 300 IPOPT iterations and ``CAP_S`` s):

* ``strike-release``: 5 km/h, 0.7 m from the table's +2.15 deg optimum up in slope;
* ``bent-contact-slope``: 5 km/h, 1.0 m from the table's level bent-contact optimum up in
  slope;
* ``bent-contact-step``: the same to +2.15 deg, then shorter steps towards 0.7 m;
* ``strike-release-speed-0.5`` / ``-0.9``: along the +4.3 deg column, from the table's
  slow solved optima (4 km/h 0.5 m, 3.5 km/h 0.9 m) up in speed to 7 / 6 km/h (the
  table's 4.5-7 km/h points there all failed);
* ``slope-5.5-0.8`` / ``slope-6-0.7`` / ``slope-6.5-0.5``: from the table's +2.15 deg
  strike-release optima (with their multipliers) up in slope to +4.3 deg in 0.54-deg
  steps (the table's ladder stage's slope rung), every converged step judged (the table's
  +4.3 points at 4.5-7 km/h all failed, its +2.15 points there solved);
* ``step-3-level``: 3 km/h level from the table's 0.9 m optimum to 1.0 m (the table's 3 km/h
  1.0 m points all failed).

Each chain stops at its first step that does not converge. Per step: IPOPT status,
iterations, cost, controls, the controls on a bound with their bound multiplier, and per
constraint kind (``ocp.hybrid.build_step_nlp(kinds=...)``) how many inequality rows are
active (|multiplier| > 1e-6) and the largest |multiplier|, and, for a failed step, the
largest violation per kind. A large multiplier is the cost's sensitivity to relaxing that
constraint: what the gait is pressed against.

``python -m bench.gaits_uphill [--part NAME ...]`` writes results/bench/gaits_uphill.json
and .md (parts are kept, so they can be run one at a time).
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

import casadi as ca
import numpy as np

from ocp.hybrid import build_step_nlp
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, stored_duals, stored_iterate, table_config
from problems.gaits.judge import judge
from problems.gaits.strategy import WARM_OPTIONS, CappedSolver, cached_solver, nlp_parameters

TABLE = Path(__file__).resolve().parents[1] / "results" / "gaits" / "kneed" / "table.csv"
CAP_S = 60.0
CHAINS = {
    "strike-release": ("strike-release", (5.0, 0.7, 2.15), [(5.0, 0.7, 2.7), (5.0, 0.7, 2.95)]),
    "bent-contact-slope": ("bent-contact", (5.0, 1.0, 0.0),
                           [(5.0, 1.0, 1.1), (5.0, 1.0, 2.15), (5.0, 1.0, 2.5), (5.0, 1.0, 2.6), (5.0, 1.0, 2.7),
                            (5.0, 1.0, 2.8)]),
    "bent-contact-step": ("bent-contact", (5.0, 1.0, 0.0),
                          [(5.0, 1.0, 1.1), (5.0, 1.0, 2.15), (5.0, 0.95, 2.15), (5.0, 0.9, 2.15), (5.0, 0.85, 2.15)]),
    "strike-release-speed-0.5": ("strike-release", (4.0, 0.5, 4.3),
                                 [(v, 0.5, 4.3) for v in (4.25, 4.5, 4.75, 5.0, 5.25, 5.5, 5.75, 6.0, 6.5, 7.0)]),
    "strike-release-speed-0.9": ("strike-release", (3.5, 0.9, 4.3),
                                 [(v, 0.9, 4.3) for v in (3.75, 4.0, 4.25, 4.5, 4.75, 5.0, 5.5, 6.0)]),
    **{f"slope-{v:g}-{m:g}": ("strike-release", (v, m, 2.15), [(v, m, d) for d in (2.69, 3.23, 3.76, 4.3)])
       for v, m in ((5.5, 0.8), (6.0, 0.7), (6.5, 0.5))},
    "step-3-level": ("strike-release", (3.0, 0.9, 0.0), [(3.0, m, 0.0) for m in (0.9125, 0.925, 0.95, 1.0)]),
}
"""Name -> (knee sequence, table point of the seed (km/h, m, deg), the steps)."""
RELAXED = {"kK1": (-100.0, 100.0), "dK1": (-10.0, 10.0), "dTo": (-50.0, 50.0)}
"""Counterfactual bounds of the chain ``bent-contact-relaxed``: the stance-knee spring and
damper and the torso damper, at 0 in the other chains, may be negative (active elements
rather than passive springs and dampers; the thesis states no bounds)."""
RELAXED_CHAIN = ("bent-contact", (5.0, 1.0, 0.0),
                 [(5.0, 1.0, 1.1), (5.0, 1.0, 2.15), (5.0, 1.0, 2.7), (5.0, 1.0, 3.2), (5.0, 1.0, 3.7), (5.0, 1.0, 4.3),
                  (5.0, 0.9, 4.3), (5.0, 0.8, 4.3), (5.0, 0.75, 4.3), (5.0, 0.7, 4.3)])
PARTS = (*CHAINS, "bent-contact-relaxed")


def _request(sequence: str, point) -> GaitRequest:
    return GaitRequest(model="kneed", speed_kmh=point[0], step_length=point[1], slope_deg=point[2],
                       knee_sequence=sequence, method="radau5", nodes=54)


SEED_COMMIT = "9b78ed0"
"""The last commit whose KW table has a bent-contact gait at 5 km/h, 1.0 m, level (the seed
of the bent-contact chains; the committed table has none since the simulator fixes)."""
_KW = "results/gaits/kneed"


def table_at(commit: str, directory: Path) -> Path:
    """The KW table (table.csv and its table.warm payloads) of ``commit``, written into
    ``directory`` with git; returns the table.csv path."""
    root = Path(__file__).resolve().parents[1]

    def show(path: str) -> bytes:
        return subprocess.run(["git", "show", f"{commit}:{path}"], cwd=root, check=True, capture_output=True).stdout

    (directory / "table.warm").mkdir()
    (directory / "table.csv").write_bytes(show(f"{_KW}/table.csv"))
    names = subprocess.run(["git", "ls-tree", "--name-only", commit, f"{_KW}/table.warm/"], cwd=root, check=True,
                           capture_output=True, text=True).stdout.split()
    for name in names:
        (directory / "table.warm" / Path(name).name).write_bytes(show(name))
    return directory / "table.csv"


def _seed(sequence: str, point) -> np.ndarray:
    """The stored optimum at ``point``: of the committed table for strike-release, of
    ``SEED_COMMIT``'s table for bent-contact."""
    if sequence == "bent-contact":
        with tempfile.TemporaryDirectory() as tmp:
            return _seed_from(table_at(SEED_COMMIT, Path(tmp)), sequence, point)
    return _seed_from(TABLE, sequence, point)


def _seed_from(path: Path, sequence: str, point) -> np.ndarray:
    table = read_table(path)
    config = table_config(table, "kneed")
    row = next(k for k in range(len(table["status"]))
               if (table["speed_kmh"][k], table["step_length_m"][k], table["slope_deg"][k]) == point)
    request, w = stored_iterate(path.with_suffix(".warm"), table, row, config)
    if request.knee_sequence != sequence:
        raise RuntimeError(f"the table's point {point} is {request.knee_sequence}, not {sequence}")
    return w


def _seed_duals(sequence: str, point) -> tuple | None:
    """The committed table's multipliers of ``sequence``'s optimum at ``point`` (None if none)."""
    table = read_table(TABLE)
    row = next(k for k in range(len(table["status"]))
               if (table["speed_kmh"][k], table["step_length_m"][k], table["slope_deg"][k]) == point)
    return stored_duals(TABLE.with_suffix(".warm"), table, row, table_config(table, "kneed")).get(sequence)


def _binding(request: GaitRequest, solution, bounds: dict) -> dict:
    """What presses on the solution: per constraint kind the active rows and multipliers
    (``bounds``: control bounds replacing the walker's)."""
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    problem = dataclasses.replace(problem, control_bounds={**problem.control_bounds, **bounds}, slope_parameter=True)
    kinds: list[str] = []
    nlp = build_step_nlp(problem, kinds)
    if len(kinds) != nlp.g.shape[0] or solution.lam_g.shape != (len(kinds),):
        raise RuntimeError("constraint kinds do not match the solver's NLP")
    g = np.asarray(ca.Function("g", [nlp.w, nlp.parameters], [nlp.g])(solution.w, nlp_parameters(request))).ravel()
    lbg, ubg = np.asarray(nlp.lbg), np.asarray(nlp.ubg)
    violation = np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0)
    kinds_arr = np.array(kinds)
    lam = np.abs(solution.lam_g)
    by_kind = {}
    for kind in dict.fromkeys(kinds):
        rows = kinds_arr == kind
        inequality = rows & (lbg != ubg)
        by_kind[kind] = dict(rows=int(rows.sum()), active=int((inequality & (lam > 1e-6)).sum()),
                             max_multiplier=float(lam[inequality].max()) if inequality.any() else None,
                             max_violation=float(violation[rows].max()))
    names = model.control_names
    P = np.asarray(solution.values["P"]).ravel()
    lam_P = nlp.layout.unpack(solution.lam_x)["P"].ravel()
    bounds = problem.control_bounds
    at_bounds = {n: dict(value=float(p), bound="lower" if abs(p - bounds[n][0]) <= 1e-6 else "upper",
                         multiplier=float(abs(q)))
                 for n, p, q in zip(names, P, lam_P) if min(abs(p - bounds[n][0]), abs(p - bounds[n][1])) <= 1e-6}
    return dict(constraints=by_kind, controls=dict(zip(names, map(float, P))), controls_at_bounds=at_bounds)


def _relaxed_solver(request: GaitRequest, options: SolverOptions):
    """(step problem, solver) of ``request``'s slope-parametric NLP with the ``RELAXED`` bounds."""
    problem = step_problem(request, request.build_model(), request.intervals)
    problem = dataclasses.replace(problem, control_bounds={**problem.control_bounds, **RELAXED}, slope_parameter=True)
    nlp = build_step_nlp(problem)
    return problem, CappedSolver(nlp, exact_derivatives(nlp), options)


def run_chain(name: str) -> list[dict]:
    relaxed = name == "bent-contact-relaxed"
    sequence, seed_point, steps = RELAXED_CHAIN if relaxed else CHAINS[name]
    # the slope chains start with the seed's multipliers, as the table's ladder stage does
    w, duals = _seed(sequence, seed_point), _seed_duals(sequence, seed_point) if name.startswith(("slope-", "step-")) else None
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    rows = []
    built = _relaxed_solver(_request(sequence, seed_point), options) if relaxed else None
    for point in [seed_point] + steps:
        request = _request(sequence, point)
        problem, solver = built if relaxed else cached_solver(request, request.intervals, options)
        start = time.perf_counter()
        solution = solver.solve(w, nlp_parameters(request), CAP_S, duals)
        row = dict(speed_kmh=point[0], step_length_m=point[1], slope_deg=point[2], ipopt_status=solution.status,
                   success=solution.success, iterations=solution.iterations, wall_s=time.perf_counter() - start,
                   cost=solution.cost, constraint_violation=solution.constraint_violation,
                   **_binding(request, solution, RELAXED if relaxed else {}))
        if (relaxed or "speed" in name or name.startswith(("slope-", "step-"))) and solution.success:
            row["judge"] = _verdict(request, problem, solution)
            if "speed" in name and row["judge"]["status"] != "solved" and \
                    (row["judge"]["transcription_error"] or np.inf) < REFINE_BELOW:
                row["refined"] = _refined(request, solution)
        rows.append(row)
        print(f"{name} {point}: {solution.status}, {solution.iterations} it, cost {solution.cost:.5g}", file=sys.stderr)
        if not solution.success and not relaxed:
            break
        if solution.success:
            w, duals = solution.w, (solution.lam_g, solution.lam_x)
    return rows


REFINE_BELOW = 1e-2
"""A speed-chain optimum judged failed with a transcription error below this is searched
again by the package's own search from it (judge and mesh refinement, ``find_gait``)."""


def _refined(request: GaitRequest, solution) -> dict:
    """The package's search (``find_gait``: its judge and mesh refinement) from ``solution``."""
    from problems.gaits.candidates import find_gait

    gait = find_gait(request, warm=solution.w, warm_request=request, warm_duals=(solution.lam_g, solution.lam_x))
    return dict(status=gait.status, reason=gait.reason, intervals=gait.request.intervals, cost=float(gait.solution.cost),
                transcription_error=gait.transcription_error,
                max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None)


def _verdict(request: GaitRequest, problem, solution) -> dict:
    """The judge's verdict on a relaxed-bounds optimum, with Fig. 4.2's quantities."""
    model = request.build_model()
    gait = judge(request, model, dataclasses.replace(step_problem(request, model, request.intervals),
                                                     control_bounds=problem.control_bounds), solution)
    x = gait.states
    return dict(status=gait.status, reason=gait.reason, transcription_error=gait.transcription_error,
                resim_error=gait.resim_error,
                max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None,
                knee_at_contact_deg=float(np.degrees(x[-1, 3] - x[-1, 4])),
                stance_knee_max_deg=float(np.degrees(np.max(x[:, 1] - x[:, 2]))),
                torso_lean_deg=float(-(np.degrees(np.mean(x[:, 0])) + request.slope_deg)))


def _g(value, spec: str) -> str:
    """``value`` formatted with ``spec``, or 'n/a' when the judge gave none."""
    return "n/a" if value is None else format(value, spec)


def markdown(report: dict) -> str:
    lines = ["# Kneed Walker towards +4.3 deg uphill: warm continuation and what binds", "",
             "`python -m bench.gaits_uphill` (see its docstring). Per step: the two constraint kinds with the largest "
             "multipliers (active inequality rows; for a step that did not converge, the largest violations), the controls "
             "on a bound (bound multiplier).", ""]
    for name, part in report["parts"].items():
        relaxed = ", bounds " + ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in part["bounds"].items()) \
            if part.get("bounds") else ""
        lines += [f"## {name} ({part['knee_sequence']}{relaxed}; load average {part['loadavg'][0]:.1f})", "",
                  "| km/h | m | deg | IPOPT | iterations | cost | largest multipliers (active rows) | controls on a bound |"
                  " judge |", "|---|---|---|---|---|---|---|---|---|"]
        for r in part["steps"]:
            if r["success"]:
                kinds = sorted(((k, v) for k, v in r["constraints"].items() if v["max_multiplier"]),
                               key=lambda kv: -kv[1]["max_multiplier"])[:2]
                pressed = ", ".join(f"{k} {v['max_multiplier']:.3g} ({v['active']})" for k, v in kinds)
            else:   # the multipliers of a non-converged iterate mean little: its largest violations
                kinds = sorted(r["constraints"].items(), key=lambda kv: -kv[1]["max_violation"])[:2]
                pressed = "violated: " + ", ".join(f"{k} {v['max_violation']:.2g}" for k, v in kinds)
            bound = ", ".join(f"{n}={b['value']:.3g} ({b['bound']}, {b['multiplier']:.2g})"
                              for n, b in r["controls_at_bounds"].items())
            j = r.get("judge")
            verdict = "-" if j is None else (
                f"{j['status']}, transcription {_g(j['transcription_error'], '.2g')}, knee at contact "
                f"{j['knee_at_contact_deg']:.2f} deg, lean {j['torso_lean_deg']:.1f} deg, max mult. "
                f"{_g(j['max_floquet'], '.3g')}" + ("" if j["status"] == "solved" else f" ({j['reason'][:90]})"))
            if r.get("refined"):
                f = r["refined"]
                verdict += (f"; refined (find_gait) on {f['intervals']} intervals: {f['status']}, transcription "
                            f"{_g(f['transcription_error'], '.2g')}, cost {f['cost']:.4g}, max mult. {_g(f['max_floquet'], '.3g')}")
            lines.append(f"| {r['speed_kmh']:g} | {r['step_length_m']:g} | {r['slope_deg']:g} | {r['ipopt_status']} | "
                         f"{r['iterations']} | {r['cost']:.4g} | {pressed} | {bound} | {verdict} |")
        lines.append("")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_uphill", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--part", action="append", choices=sorted(PARTS), help="chain(s) to run (default: all)")
    p.add_argument("--out", type=Path, default=Path("results/bench"), help="output directory (default results/bench)")
    args = p.parse_args(argv)
    path = args.out / "gaits_uphill.json"
    report = json.loads(path.read_text()) if path.exists() else {"parts": {}}
    for name in args.part or sorted(PARTS):
        steps = run_chain(name)
        sequence = CHAINS.get(name, ("bent-contact",))[0]
        report["parts"][name] = dict(knee_sequence=sequence,
                                     steps=steps, loadavg=os.getloadavg(),
                                     bounds=RELAXED if name == "bent-contact-relaxed" else {})
        args.out.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:   # the numbers first: a report that fails to format loses nothing
            tmp.write_text(json.dumps(report, indent=2) + "\n")
        with atomic_path(path.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
