"""Continuation chains of the Kneed Walker along any path of grid points, passive or with
the dampers' lower bounds relaxed (issue 16 item 2: the table's unsolved rows).

A chain (``CHAINS``) starts from a solved row of the committed table (its stored optimum and
multipliers, on its mesh) and walks through a list of grid points (e.g. a step-length
chain at a fixed speed and slope: the table's ladder stage only goes from one nearest
solved source), in rungs at most ``RUNGS`` apart (0.25 km/h, 0.05 m); each rung one warm
IPOPT solve (at most ``MAX_ITER`` iterations, ``CAP_S`` s) from the previous converged
rung's optimum and multipliers, a rung that does not converge halved once, then the chain
ends. At every grid point a converged optimum is judged by the table's gates (IPOPT
converged, the transcription's own first state re-simulates within 1e-4, targets within
1e-3) and, if it fails them, refined as ``bench.gaits_reach --refine-below inf --deep N``.

``relaxed`` chains lower the bounds of the stance-knee damper dK1 and the torso damper dTo
(passive: >= 0, where the slow downhill optima sit) to ``RELAXED`` (a negative damper puts
energy in): the damper hypothesis of the slow downhill rows tested directly. Their grid
points are judged with those bounds, refined on 1.5 times the intervals (at most
``RELAXED_REFINEMENTS`` times), and an exact gait's energy budget is taken on its exact
orbit (``bench.gaits_energy.energy_audit``: the dampers' works, J/kg per step; the model's
mass is 1 kg, so also J per step of the model; positive: put in).

``python -m bench.gaits_chain --part NAME [...] [--max-seconds S] [--deep N]`` writes
results/bench/gaits_chain.json after every rung (atomically; parts already there are kept)
and results/bench/gaits_chain.md (``bench.gaits_chain_report``). Wall times are of a shared
machine (the load average is stored per part).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from bench.gaits_chain_report import read_report, write
from bench.gaits_energy import energy_audit, transcription_audit
from bench.gaits_reach import SeedUnusable, code_version, seed_optimum, solve_step
from bench.gaits_uphill import _binding, _request, _seed_duals
from ocp.capped_solver import CappedSolver
from ocp.hybrid import build_step_nlp, step_layout
from ocp.nlp_derivatives import exact_derivatives
from ocp.resample import resample_guess
from ocp.solve import SolverOptions
from problems.gaits.judge import judge
from problems.gaits.step import step_problem
from problems.gaits.strategy import MAX_RESTORATIONS, REFINE_FACTOR, WARM_OPTIONS, nlp_parameters

RUNGS = (0.25, 0.05)
"""Largest rung (km/h, m) between two solves of a chain (the table ladder's)."""
MAX_ITER = 300
CAP_S = 150.0
RELAXED = {"dK1": (-10.0, 10.0), "dTo": (-50.0, 50.0)}
"""Counterfactual bounds of a relaxed chain (the walker's: dK1 0..10, dTo 0..50 N m s/rad per kg)."""
RELAXED_REFINEMENTS = 2
MAX_INTERVALS = 183
"""No relaxed refinement starts from this many intervals (the table's finest level)."""
TIGHTEN = (0.75, 0.5, 0.25, 0.125, 0.0)
"""Fractions of an exact relaxed gait's negative damper values its lower bounds are raised to
(``tighten``; 0: the walker's passive bounds)."""


def _col(speed: float, slope: float, lengths: Sequence[float]) -> list[tuple[float, float, float]]:
    """The grid points at ``speed`` and ``slope`` with the step ``lengths`` (m)."""
    return [(speed, m, slope) for m in lengths]


CHAINS: dict[str, tuple[str, tuple[float, float, float], list[tuple[float, float, float]], bool]] = {
    # step-length chains from a solved plain row of the same speed and slope (passive)
    "m-4.3_4.5_up": ("strike-release", (4.5, 0.7, -4.3), _col(4.5, -4.3, (0.8, 0.9, 1.0)), False),
    "m-4.3_5_up": ("strike-release", (5.0, 0.7, -4.3), _col(5.0, -4.3, (0.8, 0.9, 1.0)), False),
    "m-4.3_5.5_up": ("strike-release", (5.5, 0.8, -4.3), _col(5.5, -4.3, (0.9, 1.0)), False),
    "m-4.3_6_up": ("strike-release", (6.0, 0.8, -4.3), _col(6.0, -4.3, (0.9, 1.0)), False),
    "m-2.15_3_up": ("strike-release", (3.0, 0.6, -2.15), _col(3.0, -2.15, (0.7, 0.8, 0.9, 1.0)), False),
    "m2.15_3_down": ("strike-release", (3.0, 0.6, 2.15), _col(3.0, 2.15, (0.5,)), False),
    "m2.15_7_down": ("strike-release", (7.0, 1.0, 2.15), _col(7.0, 2.15, (0.9,)), False),
    "m4.3_5.5_down": ("strike-release", (5.5, 0.7, 4.3), _col(5.5, 4.3, (0.6, 0.5)), False),
    "m4.3_6_down": ("strike-release", (6.0, 0.7, 4.3), _col(6.0, 4.3, (0.6, 0.5)), False),
    "m4.3_6.5_down": ("strike-release", (6.5, 0.6, 4.3), _col(6.5, 4.3, (0.5,)), False),
    "m4.3_7_down": ("strike-release", (7.0, 0.6, 4.3), _col(7.0, 4.3, (0.5,)), False),
    # bent-contact (knee bent at contact) from the plain bent-contact row 4/0.8/-4.3 through the slow -4.3 rows
    # whose strike-release optima graze the ground even relaxed (bench.gaits_chain_why), never a ladder source there
    "b-4.3_4_down": ("bent-contact", (4.0, 0.8, -4.3), [(3.5, 0.7, -4.3), (3.5, 0.6, -4.3), (3.0, 0.6, -4.3),
                                                        (3.0, 0.5, -4.3)], False),
    # the slow downhill rows with the dampers' lower bounds relaxed, down in speed
    "r-4.3_0.5": ("strike-release", (3.5, 0.5, -4.3), [(3.0, 0.5, -4.3)], True),
    "r-4.3_0.6": ("strike-release", (4.0, 0.6, -4.3), [(3.5, 0.6, -4.3), (3.0, 0.6, -4.3)], True),
    "r-4.3_0.7": ("strike-release", (4.0, 0.7, -4.3), [(3.5, 0.7, -4.3), (3.0, 0.7, -4.3)], True),
    "r-2.15_0.7": ("strike-release", (3.5, 0.7, -2.15), [(3.0, 0.7, -2.15)], True),
    "r-2.15_0.8": ("strike-release", (4.0, 0.8, -2.15), [(3.5, 0.8, -2.15), (3.0, 0.8, -2.15)], True),
    "r-2.15_0.9": ("strike-release", (4.5, 0.9, -2.15), [(4.0, 0.9, -2.15), (3.5, 0.9, -2.15), (3.0, 0.9, -2.15)], True),
}
"""Name -> (knee sequence, the seed's table point (km/h, m, deg), the grid points in order,
relaxed). The knee sequence must be the seed row's stored one of the plain step NLP
(checked: the touched rows, e.g. 3-4.5 km/h 0.8 m -4.3 deg, hold another NLP's optimum).
Passive chains start where the table's ladders did not (their sources were one grid step
away in speed or slope)."""


def rungs(start: tuple[float, float, float], goal: tuple[float, float, float]) -> list[tuple[float, float, float]]:
    """Equal rungs from ``start`` to ``goal`` (km/h, m, deg; same slope), at most ``RUNGS``
    apart, ``goal`` last; raises ValueError if the slope differs."""
    if start[2] != goal[2]:
        raise ValueError(f"a chain keeps its slope: {start} -> {goal}")
    n = max(1, *(math.ceil(abs(g - s) / r - 1e-9) for s, g, r in zip(start, goal, RUNGS)))
    return [tuple(round(s + (g - s) * (k + 1) / n, 6) for s, g in zip(start[:2], goal[:2])) + (goal[2],)
            for k in range(n)]


def _dampers(model, problem, values) -> dict[str, float]:
    """The transcribed step's damper works (J/kg per step, positive: put in)."""
    totals = transcription_audit(model, problem, values)["totals"]
    return dict(stance_knee_damper=totals["stance_knee_damper"], torso_damper=totals["torso_damper"],
                swing_knee_damper=totals["swing_knee_damper"])


class RelaxedSolvers:
    """Step NLPs with other control bounds, per (sequence, intervals) built once with the
    ``RELAXED`` bounds; other bounds share that NLP's derivatives (the bounds are call-time
    arguments of IPOPT, ``ocp.layout.Layout``)."""

    def __init__(self, options: SolverOptions):
        self.options, self._built, self._solvers = options, {}, {}

    def get(self, request, bounds: Mapping[str, tuple[float, float]] = RELAXED) -> tuple[Any, CappedSolver]:
        """(problem, solver) of ``request``'s slope-parametric NLP with the walker's bounds, ``bounds`` replacing some."""
        key = (request.knee_sequence, request.intervals)
        if key not in self._built:
            problem = step_problem(request, request.build_model(), request.intervals)
            problem = dataclasses.replace(problem, control_bounds={**problem.control_bounds, **RELAXED},
                                          slope_parameter=True)
            nlp = build_step_nlp(problem)
            self._built[key] = problem, nlp, exact_derivatives(nlp)
        problem, nlp, derivatives = self._built[key]
        problem = dataclasses.replace(problem, control_bounds={**problem.control_bounds, **bounds})
        full = key + tuple(sorted(problem.control_bounds.items()))
        if full not in self._solvers:
            layout = copy.deepcopy(nlp.layout)
            block = layout.blocks["P"]
            for k, name in enumerate(problem.model.control_names):
                block.lower[k], block.upper[k] = problem.control_bounds[name]
            self._solvers[full] = CappedSolver(dataclasses.replace(nlp, layout=layout), derivatives, self.options)
        return problem, self._solvers[full]


def judged_problem(request, bounds: Mapping[str, tuple[float, float]] = RELAXED):
    """``request``'s step problem on its own slope with ``bounds`` replacing the walker's (what the judge reads)."""
    problem = step_problem(request, request.build_model(), request.intervals)
    return dataclasses.replace(problem, control_bounds={**problem.control_bounds, **bounds})


def relaxed_verdict(request, solution, solvers: RelaxedSolvers,
                    bounds: Mapping[str, tuple[float, float]] = RELAXED) -> tuple[dict, Any]:
    """The table's gates on an optimum with ``bounds``, refined on ``REFINE_FACTOR`` times the
    intervals while it fails them with a converged NLP (at most ``RELAXED_REFINEMENTS``);
    the last gait's verdict, controls, and, if exact, its exact orbit's energy budget; and the gait."""
    model = request.build_model()
    gait = judge(request, model, judged_problem(request, bounds), solution)
    made = 0
    while gait.status != "solved" and made < RELAXED_REFINEMENTS and gait.problem.intervals < MAX_INTERVALS:
        finer = dataclasses.replace(request, nodes=int(math.ceil(REFINE_FACTOR * gait.problem.intervals)))
        fine_problem, solver = solvers.get(finer, bounds)
        guess = solver.nlp.layout.pack(resample_guess(gait.problem, gait.solution.values, fine_problem))
        trial = solver.solve(guess, nlp_parameters(finer), CAP_S, max_restorations=MAX_RESTORATIONS)
        if not trial.success:
            break
        gait, made = judge(finer, model, judged_problem(finer, bounds), trial), made + 1
    out = dict(status=gait.status, reason=gait.reason, intervals=gait.problem.intervals, refinements=made,
               transcription_error=gait.transcription_error, resim_error=gait.resim_error,
               cost=float(gait.solution.cost), controls=gait.controls,
               max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None,
               transcribed=_dampers(model, gait.problem, step_layout(gait.problem).unpack(gait.solution.w)))
    if gait.status == "solved":
        audit = energy_audit(model, gait.x0, np.array([gait.controls[n] for n in model.control_names]))
        out["exact"] = dict(totals=audit["totals"], climb=audit["climb"], collision=audit["collision"],
                            impulse=audit["impulse"], limit_strikes=audit["limit_strikes"], residual=audit["residual"],
                            period_s=audit["period_s"], step_length_m=audit["step_length_m"])
    return out, gait


def tighten(request, gait, solvers: RelaxedSolvers) -> list[dict]:
    """From an exact relaxed gait, the dampers' lower bounds raised towards the passive 0 in
    ``TIGHTEN`` fractions of the gait's own negative values (dK1, dTo), each a warm solve
    from the last converged one on its mesh, judged (and refined) with those bounds, until a
    solve does not converge: down to which bound the point still has an exact gait on this
    path (a path's end, not a proof that no gait exists beyond it)."""
    rows = []
    negative = {n: min(gait.controls[n], 0.0) for n in RELAXED}
    for fraction in TIGHTEN:
        bounds = {n: (fraction * v, RELAXED[n][1]) for n, v in negative.items()}
        at = dataclasses.replace(request, nodes=gait.problem.intervals)
        problem, solver = solvers.get(at, bounds)
        start = time.perf_counter()
        solution = solver.solve(gait.solution.w, nlp_parameters(at), CAP_S, (gait.solution.lam_g, gait.solution.lam_x),
                                max_restorations=MAX_RESTORATIONS)
        row = dict(fraction=fraction, bounds=bounds, ipopt_status=solution.status, success=bool(solution.success),
                   iterations=solution.iterations, wall_s=time.perf_counter() - start)
        rows.append(row)
        if not solution.success:
            break
        row["judge"], gait = relaxed_verdict(at, solution, solvers, bounds)   # converged: the next raise starts there
    return rows


def relaxed_step(request, w, duals, solvers: RelaxedSolvers, grid: bool, raise_bounds: bool = True) -> tuple[dict, Any]:
    """One warm solve of a relaxed chain at ``request``: its row and the solution (at a grid
    point with an exact gait using negative damping, ``tighten`` from it if ``raise_bounds``)."""
    problem, solver = solvers.get(request)
    start = time.perf_counter()
    solution = solver.solve(w, nlp_parameters(request), CAP_S, duals, max_restorations=MAX_RESTORATIONS)
    row = dict(ipopt_status=solution.status, success=bool(solution.success), iterations=solution.iterations,
               wall_s=time.perf_counter() - start, cost=float(solution.cost),
               **_binding(request, solution, RELAXED))
    if solution.success:
        row["dampers"] = _dampers(request.build_model(), problem, step_layout(problem).unpack(solution.w))
        if grid:
            row["judge"], gait = relaxed_verdict(request, solution, solvers)
            if raise_bounds and gait.status == "solved" and any(gait.controls[n] < 0.0 for n in RELAXED):
                row["tighten"] = tighten(request, gait, solvers)
    return row, solution


def run_chain(name: str, deadline: float, save: Callable[[dict], None], deep: int,
              raise_bounds: bool = True) -> dict[str, Any]:
    """The chain ``CHAINS[name]`` (``save(part)`` after every rung); no rung starts after
    ``deadline`` (perf_counter; the part is then stored unfinished)."""
    sequence, seed, points, relaxed = CHAINS[name]
    part = dict(key=name, knee_sequence=sequence, seed=list(seed), points=[list(p) for p in points], relaxed=relaxed,
                bounds=RELAXED if relaxed else {}, deep=deep, steps=[], finished=False, loadavg=list(os.getloadavg()))
    try:
        (nodes, w), duals = seed_optimum(sequence, seed), _seed_duals(sequence, seed)
    except SeedUnusable as exc:
        part.update(seed_error=str(exc), finished=True)
        save(part)
        return part
    part["intervals"] = nodes
    options = SolverOptions(max_iter=MAX_ITER, extra=dict(WARM_OPTIONS))
    solvers = RelaxedSolvers(options)

    def solve(point, grid: bool):
        request = dataclasses.replace(_request(sequence, point), nodes=nodes)
        if relaxed:
            return relaxed_step(request, w, duals, solvers, grid, raise_bounds)
        return solve_step(request, w, duals, options, math.inf if grid else 0.0, deep if grid else 0)

    row, _ = solve(seed, True)
    part["steps"].append(dict(row, point=list(seed), seed=True, grid=True))
    save(part)
    at = seed
    for goal in points:
        for rung in rungs(at, goal):
            tries = [rung, tuple(round(0.5 * (a + r), 6) for a, r in zip(at, rung))]
            for k, target in enumerate(tries):
                if time.perf_counter() > deadline:
                    return part
                row, solution = solve(target, target == goal)
                part["steps"].append(dict(row, point=list(target), grid=target == goal))
                part["loadavg"] = list(os.getloadavg())
                save(part)
                print(f"{name} {target}: {row['ipopt_status']}, {row['iterations']} it, judge "
                      f"{(row.get('judge') or {}).get('status', '-')}", file=sys.stderr, flush=True)
                if solution.success:
                    at, w, duals = target, solution.w, (solution.lam_g, solution.lam_x)
                    break
                if k == 1:                       # the halving did not converge either: the chain ends
                    part["finished"] = True
                    save(part)
                    return part
            if at != rung:                       # converged only at the half rung: go on from there
                row, solution = solve(rung, rung == goal)
                part["steps"].append(dict(row, point=list(rung), grid=rung == goal))
                save(part)
                print(f"{name} {rung} again: {row['ipopt_status']}, {row['iterations']} it", file=sys.stderr, flush=True)
                if not solution.success:
                    part["finished"] = True
                    save(part)
                    return part
                at, w, duals = rung, solution.w, (solution.lam_g, solution.lam_x)
    part["finished"] = True
    save(part)
    return part


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(prog="python -m bench.gaits_chain", description=__doc__.split("\n\n")[0])
    p.add_argument("--part", action="append", choices=sorted(CHAINS), required=True, help="chain(s) to run")
    p.add_argument("--max-seconds", type=float, default=math.inf, help="no rung starts after this many s")
    p.add_argument("--deep", type=int, default=1, help="deeper refinements of a passive grid point (default 1)")
    p.add_argument("--no-tighten", action="store_true", help="relaxed chains: do not raise the bounds at exact gaits")
    p.add_argument("--out", default="results/bench/gaits_chain.json", help="JSON output path")
    args = p.parse_args(argv)
    if not args.max_seconds > 0 or args.deep < 0:
        p.error("--max-seconds must be positive and --deep >= 0")
    out = Path(args.out)
    report = read_report(out)
    report.setdefault("commands", []).append(dict(command=" ".join(["python -m bench.gaits_chain", *(
        sys.argv[1:] if argv is None else argv)]), code=code_version(), loadavg=list(os.getloadavg())))
    deadline = time.perf_counter() + args.max_seconds

    def save(part: dict) -> None:
        report["parts"][part["key"]] = part
        write(out, report)

    for name in args.part:
        if not run_chain(name, deadline, save, args.deep, not args.no_tighten)["finished"]:
            break
    return 0


if __name__ == "__main__":
    sys.exit(main())
