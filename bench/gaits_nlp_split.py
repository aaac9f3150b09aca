"""Where one Kneed Walker table solve spends its time at the NLP level, a typical solved row
against a typical failed attempt, and IPOPT-level levers measured side by side (issue 16 item 3).

Each case is one warm solve as the table makes it, from the optimum (and multipliers) stored
in a solved point's payload of the committed table (``results/gaits/kneed/table.warm``,
``table_ladder.source_optimum``) to a target, with the source's knee sequence:

* ``first-pass``: a first-pass solve (a grid neighbour one speed step away, at most
  ``FIRST_PASS_MAX_ITER`` iterations), at points the committed table solved (from other starts);
* ``rung``: the first rung of a ladder the committed table's evidence lists as failed
  (``table_ladder.climb``'s options: ``RUNG_MAX_ITER`` iterations, ``RUNG_MAX_CPU_S`` of CPU).

Every IPOPT solve, the mesh refinements after a converged one included (``strategy.refine``,
at most ``LEVELS`` levels as the ladder stage refines, while the transcription error exceeds
the judge's gate), is split by IPOPT's own timing statistics (``print_timing_statistics``,
CPU s, robust to the load): the whole algorithm, the KKT solves (symbolic and numeric
factorisations, back-solves) and the function evaluations (derivatives); and by its
iteration log: restoration-phase iterations, iterations that needed an inertia correction
(``lg(rg)`` set) and line-search trials. Then the judge, timed whole and in parts
(``bench.gaits_split.judge_parts``: re-simulation, refinement to the exact orbit, Floquet).
The one-time build of the expanded derivatives of each NLP structure (once per process in a
table) is timed apart.

A variant is a set of IPOPT options added to every solve of a case (``VARIANTS``); variants
run one after the other in one process on the same NLPs, so their ratios hold under the load.

``python -m bench.gaits_nlp_split --variants committed [--cases all]`` adds rows to
results/bench/gaits_nlp_split.json (rewritten after every case); ``--report`` writes the .md.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import json
import math
import os
import re
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

import casadi

from bench.gaits_split import judge_parts
from ocp.capped_solver import CappedSolver
from ocp.restoration import RestorationWatch
from ocp.solve import Solver, SolverOptions
from ocp.sweep_store import load_payload, payload_name
from problems.common.atomic import atomic_path
from problems.gaits import strategy
from problems.gaits.judge import judge
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, table_config
from problems.gaits.table_ladder import RUNG_MAX_CPU_S, RUNG_MAX_ITER, dict_request, source_optimum

ROOT = Path(__file__).resolve().parents[1]
TABLE_DIR = ROOT / "results" / "gaits" / "kneed"
OUT = ROOT / "results" / "bench" / "gaits_nlp_split"
FIRST_PASS_MAX_ITER = 300
LEVELS = 3
"""Refinement levels after a converged solve (the ladder stage's ``--refinements 3``)."""
CASES = {
    # (kind, source (km/h, m, deg), target)
    "s1": ("first-pass", (5.0, 0.7, 0.0), (4.5, 0.7, 0.0)),
    "s2": ("first-pass", (5.0, 0.6, 0.0), (5.5, 0.6, 0.0)),
    "s3": ("first-pass", (5.5, 0.7, 2.15), (5.0, 0.7, 2.15)),
    "s4": ("first-pass", (6.0, 0.8, 4.3), (6.5, 0.8, 4.3)),
    "s5": ("first-pass", (4.5, 0.6, -2.15), (4.0, 0.6, -2.15)),
    "f1": ("rung", (3.0, 0.9, 0.0), (3.0, 0.9, -0.5375)),
    "f2": ("rung", (3.5, 0.7, -2.15), (3.5, 0.7, -2.6875)),
    "f3": ("rung", (4.0, 0.7, -4.3), (3.9166666666666665, 0.75, -4.3)),
    "f4": ("rung", (4.5, 0.9, -2.15), (4.5, 0.925, -2.6875)),
}
"""The sample: first-pass solves and the first rungs of failed ladders of the committed
table (its evidence: e.g. 3/0.9/-2.15's ladder 'from (3 km/h, 0.9 m, 0 deg) ... (3 km/h, 0.9 m,
-0.5375 deg) IPOPT Maximum_Iterations_Exceeded, 120 iterations')."""
VARIANTS = {
    "committed": {},
    "amf": {"mumps_pivot_order": 2},
    "metis": {"mumps_pivot_order": 5},
    "pivtolmax": {"mumps_pivtolmax": 1e-4},
    "blas1": {},
}
"""IPOPT options added to every solve of a case: as committed, MUMPS's AMF or METIS ordering
(IPOPT's default 7 lets MUMPS choose), a pivot tolerance IPOPT may raise to at most 1e-4
instead of 0.1 (a raised tolerance delays pivots and adds fill); ``blas1``: the committed options
with one thread in the OpenBLAS that CasADi's MUMPS calls (``BLAS_THREADS``; its default is one
per core, and IPOPT's CPU timers count every thread)."""
BLAS_THREADS = {"blas1": 1}
"""Variants that set the OpenBLAS thread count of CasADi's MUMPS for their case (then restored)."""


@contextmanager
def blas_threads(count: int | None):
    """The OpenBLAS bundled with CasADi (``libcasadi-tp-openblas``) at ``count`` threads
    inside the block (None: unchanged)."""
    if count is None:
        yield
        return
    lib = ctypes.CDLL(str(Path(casadi.__file__).parent / "libcasadi-tp-openblas.so"))
    before = lib.openblas_get_num_threads()
    lib.openblas_set_num_threads(count)
    try:
        yield
    finally:
        lib.openblas_set_num_threads(before)
_ROW = re.compile(r"^\s*(\d+)(r?)\s+\S+\s+\S+\s+\S+\s+\S+\s+\S+\s+(\S+)\s+\S+\s+\S+\s+(\d+)\s*$")
TIMERS = {"algorithm": "OverallAlgorithm", "kkt_solves": "PDSystemSolverTotal",
          "linear_solver": "StdAugSystemSolverMultiSolve", "symbolic": "LinearSystemSymbolicFactorization",
          "back_solve": "LinearSystemBackSolve", "functions": "Function Evaluations", "hessian": "Lagrangian Hessian"}
"""IPOPT timers read (CPU s). With MUMPS the numeric factorisations are not timed apart: they
are the linear solver's time less the symbolic factorisation and the back-solves."""


def ipopt_split(text: str) -> dict:
    """From an IPOPT output file (file_print_level 5, timing statistics on): CPU s of each
    ``TIMERS`` part (NaN if absent), and per iteration restoration flags, inertia corrections, line-search trials."""
    split = {}
    for key, label in TIMERS.items():
        m = re.search(rf"^\s*{re.escape(label)}\.*:\s+([\d.]+)\s+\(sys:\s+[\d.]+\s+wall:\s+([\d.]+)\)", text, re.M)
        split[f"{key}_cpu_s"] = float(m.group(1)) if m else math.nan
    rows = [m for m in map(_ROW.match, text.splitlines()) if m]
    split["restoration_iterations"] = sum(m.group(2) == "r" for m in rows)
    split["corrected_iterations"] = sum(m.group(3) != "-" for m in rows)
    split["line_search_trials"] = sum(int(m.group(4)) for m in rows)
    return split


class Tracer:
    """Every ``CappedSolver.solve`` of the process, made on a fresh IPOPT instance with the
    variant's options, the timing statistics and an output file, recorded in ``solves``."""

    def __init__(self, variant: dict):
        self.variant, self.solves, self.logdir = variant, [], Path(tempfile.mkdtemp(prefix="gaits_nlp_split_"))

    @contextmanager
    def patched(self):
        tracer = self

        def solve(capped, guess, parameters, max_wall_time=math.inf, duals=None, max_restorations=None):
            log = tracer.logdir / f"{len(tracer.solves)}.log"
            extra = {**capped._options.extra, **tracer.variant, "output_file": str(log), "file_print_level": 5,
                     "print_timing_statistics": "yes"}
            if math.isfinite(max_wall_time):
                extra["max_wall_time"] = max(float(max_wall_time), 1e-6)
            watch = RestorationWatch(capped.nlp.w.shape[0], capped.nlp.g.shape[0], capped.nlp.parameters.shape[0])
            start = time.perf_counter()
            solver = Solver(capped.nlp, dataclasses.replace(capped._options, extra=extra),
                            derivatives=capped._derivatives, iteration_callback=watch)
            instance_s = time.perf_counter() - start
            lam_g = lam_x = None
            if duals is not None and duals[0].shape == (capped.nlp.g.shape[0],) and duals[1].shape == guess.shape:
                lam_g, lam_x = duals
            watch.arm(max_restorations, time.perf_counter() + max_wall_time)
            cpu = time.process_time()
            solution = solver.solve(guess, parameters, lam_g=lam_g, lam_x=lam_x)
            if watch.stop_status is not None and solution.status == "User_Requested_Stop":
                solution = dataclasses.replace(solution, status=watch.stop_status)
            tracer.solves.append({"unknowns": int(capped.nlp.w.shape[0]), "instance_s": instance_s,
                                  "status": solution.status, "success": solution.success,
                                  "iterations": solution.iterations, "wall_s": solution.wall_time,
                                  "cpu_s": time.process_time() - cpu, "cost": solution.cost,
                                  **ipopt_split(log.read_text() if log.exists() else "")})
            return solution

        with mock.patch.object(CappedSolver, "solve", solve):
            yield self


def _point(values) -> dict:
    return dict(zip(("speed_kmh", "step_length_m", "slope_deg"), (float(v) for v in values)))


def run_case(name: str, variant: str, config) -> dict:
    """One case under one variant: the warm solve, refinements, judge (module doc)."""
    kind, source, target = CASES[name]
    payload = load_payload(TABLE_DIR / "table.warm" / payload_name(_point(source)))
    _, sequence, w, duals = source_optimum(config, payload)
    request = dict_request(config, _point(target), sequence)
    model = request.build_model()
    max_iter = FIRST_PASS_MAX_ITER if kind == "first-pass" else RUNG_MAX_ITER
    cap = {} if kind == "first-pass" else {"max_cpu_time": RUNG_MAX_CPU_S}
    options = SolverOptions(max_iter=max_iter, extra={**strategy.WARM_OPTIONS, **cap})
    start = time.perf_counter()
    _, solver = strategy.cached_solver(request, request.intervals, options)
    build_s = time.perf_counter() - start
    problem = step_problem(request, model, request.intervals)
    tracer = Tracer(VARIANTS[variant])
    with tracer.patched(), blas_threads(BLAS_THREADS.get(variant)):
        solution = solver.solve(w, strategy.nlp_parameters(request), math.inf, duals,
                                max_restorations=strategy.MAX_RESTORATIONS)
        error = strategy.transcription_error(model, solution) if solution.success else math.inf
        refine_start = time.perf_counter()
        found = strategy.refine(request, model, problem, solution,
                                SolverOptions(max_iter=strategy.WARM_MAX_ITER), LEVELS)
        refine_s = time.perf_counter() - refine_start
    record = dict(case=name, kind=kind, variant=variant, source=list(source), target=list(target), sequence=sequence,
                  with_duals=duals is not None, build_s=build_s, solves=tracer.solves, first_transcription_error=error,
                  refine_wall_s=refine_s, intervals=found[0].intervals, loadavg=os.getloadavg()[0],
                  blas_threads=BLAS_THREADS.get(variant, os.environ.get("OPENBLAS_NUM_THREADS", "unset")))
    if solution.success:
        start = time.perf_counter()
        gait = judge(*found)
        judge_s = time.perf_counter() - start
        record.update(judge_s=judge_s, **judge_parts(found[1], gait, judge_s), status=gait.status,
                      transcription_error=gait.transcription_error, cost=gait.solution.cost,
                      w=found[3].w.tolist())
    else:
        record.update(status="failed", cost=solution.cost)
    return record


def _load(path: Path) -> list[dict]:
    return json.loads(path.read_text()) if path.exists() else []


def _save(path: Path, rows: list[dict]) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(rows, indent=1, default=float) + "\n")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_nlp_split", description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", default="all", help=f"comma-separated of {','.join(CASES)} or 'all' (default)")
    p.add_argument("--variants", default="committed", help=f"comma-separated of {','.join(VARIANTS)}")
    p.add_argument("--report", action="store_true", help="only write the .md from the stored .json")
    p.add_argument("--out", type=Path, default=OUT, help="output stem (default results/bench/gaits_nlp_split)")
    args = p.parse_args(argv)
    cases = list(CASES) if args.cases == "all" else args.cases.split(",")
    variants = args.variants.split(",")
    if any(c not in CASES for c in cases) or any(v not in VARIANTS for v in variants):
        print(f"error: cases from {','.join(CASES)}, variants from {','.join(VARIANTS)}", file=sys.stderr)
        return 2
    json_path, md_path = args.out.with_suffix(".json"), args.out.with_suffix(".md")
    if args.report:
        from bench.gaits_nlp_split_report import report_markdown
        with atomic_path(md_path) as tmp:
            tmp.write_text(report_markdown(_load(json_path), TABLE_DIR / "table.csv",
                                           json_path.with_name(json_path.stem + "_logs")))
        return 0
    table = read_table(TABLE_DIR / "table.csv")
    config = table_config(table, "kneed")
    rows = _load(json_path)
    for case in cases:
        for variant in variants:
            record = run_case(case, variant, config)
            rows = [r for r in rows if (r["case"], r["variant"]) != (case, variant)] + [record]
            _save(json_path, rows)
            s = record["solves"]
            print(f"{case} {variant}: {record['status']}, {sum(x['iterations'] for x in s)} iterations in "
                  f"{len(s)} solves, {sum(x['cpu_s'] for x in s):.1f} CPU s, cost {record['cost']:.10g}",
                  file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
