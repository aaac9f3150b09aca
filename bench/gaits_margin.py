"""The constraint-torque margin (``problems.gaits.step.TORQUE_MARGIN``: locked knees held by
tau_v >= 1e-3 N m inside their phase) against none, side by side on Kneed Walker table
points warm-started as the table did (issue 16 items 1 and 3).

Per point: the warm start is the stored optimum (and multipliers, where stored) of the
source point the table's evidence names; the step NLP (strike-release, Radau-5, 54
intervals, slope as a parameter) is built once, its exact derivatives shared by both
bound sets (the margin changes only bounds); each variant is solved (at most 300 IPOPT
iterations) and judged (re-simulation of the transcription's x0, refinement, Floquet).
Per variant: IPOPT status, iterations, solve wall time, cost, the judge's verdict and the
transcription's re-simulation error; and the constraint violation per iteration, to test
an early stop of hopeless solves ("violation not decreasing over N iterations").

``python -m bench.gaits_margin --point TARGET:SOURCE`` (each KMH,M,DEG; repeatable) adds
rows to results/bench/gaits_margin.json; ``--report`` writes the .md.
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

from ocp.hybrid import build_step_nlp
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import IterationCallback, Solver, SolverOptions
from ocp.stride import NoHeelStrike, stride
from problems.common.atomic import atomic_path
from problems.gaits.judge import judge
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.stored import nearest_start
from problems.gaits.strategy import WARM_OPTIONS, WARM_MAX_ITER, _matching_guess, nlp_parameters

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "results" / "gaits" / "kneed" / "table.csv"
OUT = ROOT / "results" / "bench" / "gaits_margin"
STALL_RULES = ((40, 100), (50, 120), (80, 150))
"""(window N, first iteration checked) of the early-stop rule tested: stop at iteration i
>= first when the least violation of the last N iterations is >= half the least one
before them (and > 1e-6)."""


class _Violation(IterationCallback):
    """Per IPOPT iteration: (seconds, objective, max constraint violation)."""

    def __init__(self, nlp):
        IterationCallback.__init__(self, nlp.w.shape[0], nlp.g.shape[0], nlp.parameters.shape[0])
        self.lbg, self.ubg = np.asarray(nlp.lbg), np.asarray(nlp.ubg)
        self.rows: list[tuple[float, float, float]] = []
        self.start = time.perf_counter()
        self.construct("violation_trace", {})

    def eval(self, arg):
        g = np.asarray(arg[2]).ravel()
        violation = float(np.max(np.maximum(self.lbg - g, 0) + np.maximum(g - self.ubg, 0)))
        self.rows.append((time.perf_counter() - self.start, float(arg[1]), violation))
        return [0]


def _request(point) -> GaitRequest:
    return GaitRequest(model="kneed", speed_kmh=point[0], step_length=point[1], slope_deg=point[2],
                       knee_sequence="strike-release", method="radau5", nodes=54)


def run(target, source) -> dict:
    request = _request(target)
    _, starts = nearest_start(TABLE, _request(source))
    w, _, *duals = starts["strike-release"]
    model = request.build_model()
    margin_problem = dataclasses.replace(step_problem(request, model, request.intervals), slope_parameter=True)
    start = time.perf_counter()
    nlps = {"margin": build_step_nlp(margin_problem),
            "none": build_step_nlp(dataclasses.replace(margin_problem, torque_margin=0.0))}
    derivatives = exact_derivatives(nlps["margin"])
    build_s = time.perf_counter() - start
    guess = _matching_guess(request, margin_problem, w)
    lam = duals[0] if duals and duals[0] is not None and guess.shape == w.shape else (None, None)
    options = SolverOptions(max_iter=WARM_MAX_ITER, extra=dict(WARM_OPTIONS))
    result = {"target": list(target), "source": list(source), "with_multipliers": lam[0] is not None,
              "build_s": build_s, "variants": {}}
    for name, nlp in nlps.items():
        trace = _Violation(nlp)
        solver = Solver(nlp, options, derivatives=derivatives, iteration_callback=trace)
        trace.start = time.perf_counter()
        solution = solver.solve(guess, nlp_parameters(request), lam_g=lam[0], lam_x=lam[1])
        problem = margin_problem if name == "margin" else dataclasses.replace(margin_problem, torque_margin=0.0)
        gait = judge(request, model, problem, solution)
        result["variants"][name] = {
            "status": solution.status, "iterations": solution.iterations, "solve_s": solution.wall_time,
            "cost": solution.cost, "verdict": gait.status, "transcription_error": gait.transcription_error,
            "events": _events(model, solution), "trace": trace.rows}
    result["loadavg"] = os.getloadavg()
    return result


def _events(model, solution) -> list[tuple[str, float]]:
    """(kind, time s) of the events of one step simulated from the transcription's x0."""
    x0, p = np.asarray(solution.values["X0"])[0], np.asarray(solution.values["P"]).ravel()
    period = float(np.asarray(solution.values["duration"]).squeeze())
    try:
        return [(e.kind, e.time) for e in stride(model, x0, p, t_max=3 * period + 1.0).trajectory.events]
    except (NoHeelStrike, RuntimeError):
        return []


def stall_stop(violations: np.ndarray, window: int, first: int) -> int | None:
    """The iteration at which the early-stop rule of ``STALL_RULES`` would stop, or None."""
    for i in range(first, len(violations)):
        recent, before = violations[i - window:i].min(), violations[:i - window].min()
        if recent > 1e-6 and recent >= 0.5 * before:
            return i
    return None


def markdown(rows: list[dict]) -> str:
    lines = ["# Torque margin vs none on warm-started KW table points (issue 16 items 1, 3)", "",
             "`python -m bench.gaits_margin` (see its docstring); single interactive runs, ratios within a row are "
             "side by side in one process.", "",
             "| target km/h, m, deg | from | variant | IPOPT | iterations | solve s | cost | verdict | "
             "transcription error | " + " | ".join(f"stall stop N={n} from {f}" for n, f in STALL_RULES) + " |",
             "|---|---|---|---|---|---|---|---|---|" + "---|" * len(STALL_RULES)]
    for r in rows:
        for name, v in r["variants"].items():
            violations = np.array([t[2] for t in v["trace"]])
            stops = [stall_stop(violations, n, f) for n, f in STALL_RULES]
            lines.append(f"| {', '.join(f'{a:g}' for a in r['target'])} | {', '.join(f'{a:g}' for a in r['source'])}"
                         f"{' (+mult.)' if r['with_multipliers'] else ''} | {name} | {v['status']} | {v['iterations']} "
                         f"| {v['solve_s']:.1f} | {v['cost']:.6g} | {v['verdict']} | {v['transcription_error']:.1e} | "
                         + " | ".join("-" if s is None else str(s) for s in stops) + " |")
    solved = [v for r in rows for v in r["variants"].values() if v["status"] == "Solve_Succeeded"]
    for n, f in STALL_RULES:
        killed = sum(stall_stop(np.array([t[2] for t in v["trace"]]), n, f) is not None for v in solved)
        lines.append(f"\nStall rule N={n} from iteration {f}: would stop {killed} of the {len(solved)} solves that "
                     "converged.")
    lines.append("\nEvents of the step simulated from each variant's transcription x0 (s):\n")
    for r in rows:
        for name, v in r["variants"].items():
            if v.get("events"):
                lines.append(f"* {', '.join(f'{a:g}' for a in r['target'])} {name}: "
                             + ", ".join(f"{kind} {t:.4f}" for kind, t in v["events"]))
    lines.append("\nLoad average after each point: " + ", ".join(f"{r['loadavg'][0]:.1f}" for r in rows) + ".")
    return "\n".join(lines) + "\n"


def _point(text: str):
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 3:
        raise ValueError(f"a point is KMH,M,DEG, got {text!r}")
    return values


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.gaits_margin", description=__doc__.split("\n\n")[0])
    parser.add_argument("--point", action="append", default=[],
                        help="TARGET:SOURCE, each KMH,M,DEG: solve TARGET warm from the table's SOURCE optimum")
    parser.add_argument("--report", action="store_true", help="write results/bench/gaits_margin.md from the json")
    args = parser.parse_args(argv)
    try:
        pairs = [tuple(_point(part) for part in text.split(":")) for text in args.point]
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if any(len(pair) != 2 for pair in pairs) or not (pairs or args.report):
        print("error: give --point TARGET:SOURCE and/or --report", file=sys.stderr)
        return 2
    path = OUT.with_suffix(".json")
    rows = json.loads(path.read_text()) if path.exists() else []
    for target, source in pairs:
        result = run(target, source)
        rows = [r for r in rows if (tuple(r["target"]), tuple(r["source"])) != (target, source)] + [result]
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(rows, default=float))
        print(f"{target} from {source}: " + ", ".join(f"{k} {v['iterations']} it {v['verdict']}"
                                                       for k, v in result["variants"].items()), file=sys.stderr)
    if args.report:
        with atomic_path(OUT.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
