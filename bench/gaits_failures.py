"""Where failed Kneed Walker table points spend their time, and which early failure test
would stop them without stopping a solve that converges (issue 16 items 1 and 3).

Each point is solved exactly as the table does (``problems.gaits.table.solve_budgeted``:
every candidate knee sequence of the 'thesis' setting, warm starts, conversions,
continuation and cold fallback, the per-point budget shared by the candidates, the
judge), with every IPOPT solve traced: which path of the search made it (direct warm
solve, continuation step, cold start, solve at the converted iterate's source, mesh
refinement), its knee sequence, iterations, status and wall time, and per IPOPT
iteration (from IPOPT's own iteration log, ``output_file``) the primal and dual
infeasibility, barrier parameter, step sizes, line-search trials and whether the
iteration is in the restoration phase, plus the wall clock at each iteration (iteration
callback). The judge is timed apart (first re-simulation, fixed-point polish).

Two kinds of runs: ``--as-table`` points of the committed table started as the table
started them (the earlier table's optimum at the same point, ``EARLIER``: its rule 0):
its failures, and the solved points whose solves took the most iterations (the hard
solves an early stop must not kill); ``--from-neighbour`` points started from a solved
neighbour's payload in the committed table (continuation, as in a fresh table); and
``--cold`` searches from the walker's heuristic guess (no judge).
``--report`` evaluates early-stop rules on every traced solve: a rule
is admissible only if it stops none of the solves that converged to a gait the judge
passed; it reports the IPOPT seconds each rule saves on the others.

``python -m bench.gaits_failures --as-table 3.5,0.8,0 --from-neighbour 5,0.7,0:5.5,0.7,0`` adds
points to results/bench/gaits_failures.json (rewritten after every solve, so a run cut
by its time limit keeps what it measured); ``--report`` writes the .md.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path
from unittest import mock

import numpy as np

from ocp.restoration import RestorationWatch
from ocp.solve import Solver
from ocp.sweep_store import load_payload, payload_name
from problems.common.atomic import atomic_path
from problems.gaits import judge as judge_module
from problems.gaits import strategy, table_points
from problems.gaits.request import GaitRequest
from problems.gaits.stored import read_table, table_config
from problems.gaits.table import solve_budgeted

ROOT = Path(__file__).resolve().parents[1]
TABLE_DIR = ROOT / "results" / "gaits" / "kneed"
OUT = ROOT / "results" / "bench" / "gaits_failures"
EARLIER = "6f59b80"
"""Commit of the earlier KW table whose optimum at the same point every point of the
committed table started from (``--warm-table``, the table's scheduler rule 0)."""
BUDGET_S = 120.0
"""The committed table's per-point budget (s) of a first pass (``FIRST_PASS_S``)."""
PATHS = ("search_point", "_continue", "_cold_solve", "_refine", "_warm_solve")
_ITERATION = re.compile(r"^\s*(\d+)(r?)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)"
                        r"\s+(\S+?)([a-zA-Z]?)\s+(\d+)\s*$")


class _Clock(RestorationWatch):
    """The solver's own watch (``ocp.restoration``: deadline, restoration entries), which
    also records the wall clock (s since ``start``), the max constraint violation and
    whether the iterate repeated (a restoration entry) at each IPOPT iteration."""

    def __init__(self, nlp):
        self.lbg, self.ubg = np.asarray(nlp.lbg), np.asarray(nlp.ubg)
        self.rows: list[tuple[float, float]] = []
        self.repeats: list[bool] = []
        self.start = time.perf_counter()
        RestorationWatch.__init__(self, nlp.w.shape[0], nlp.g.shape[0], nlp.parameters.shape[0])

    def eval(self, arg):
        g = np.asarray(arg[2]).ravel()
        violation = float(np.max(np.maximum(self.lbg - g, 0) + np.maximum(g - self.ubg, 0), initial=0.0))
        self.rows.append((time.perf_counter() - self.start, violation))
        boundaries = self.boundaries
        stop = RestorationWatch.eval(self, arg)
        self.repeats.append(self.boundaries > boundaries)
        return stop


def parse_ipopt_log(text: str) -> dict[str, list]:
    """Per iteration of an IPOPT log (file_print_level 5): restoration flag, inf_pr,
    inf_du, log10(mu), alpha_pr and line-search trials."""
    rows = {"restoration": [], "inf_pr": [], "inf_du": [], "lg_mu": [], "alpha_pr": [], "ls": []}
    for line in text.splitlines():
        m = _ITERATION.match(line)
        if m is None:
            continue
        rows["restoration"].append(m.group(2) == "r")
        rows["inf_pr"].append(float(m.group(4)))
        rows["inf_du"].append(float(m.group(5)))
        rows["lg_mu"].append(float(m.group(6)))
        rows["alpha_pr"].append(float(m.group(10)))
        rows["ls"].append(int(m.group(12)))
    return rows


class Recorder:
    """Traces every IPOPT solve, search and judge of one process (see the module doc)."""

    def __init__(self, on_event):
        self.on_event = on_event
        self.events: list[dict] = []
        self.sequence = None
        self.logdir = Path(tempfile.mkdtemp(prefix="gaits_failures_"))
        self._search, self._judge = table_points.search, table_points.judge
        self._stride, self._polish = judge_module.stride, judge_module.polish_fixed_point

    def patches(self) -> ExitStack:
        stack = ExitStack()
        stack.enter_context(mock.patch.object(strategy.CappedSolver, "solve", self._traced_solve()))
        stack.enter_context(mock.patch.object(table_points, "search", self._traced_search))
        stack.enter_context(mock.patch.object(table_points, "judge", self._traced_judge))
        stack.enter_context(mock.patch.object(strategy, "cached_solver",
                                              self._timed("build", strategy.cached_solver, least_s=0.2)))
        stack.enter_context(mock.patch.object(table_points, "_converted_start",
                                              self._timed("conversion", table_points._converted_start)))
        stack.enter_context(mock.patch.object(judge_module, "stride", self._timed("judge stride", self._stride)))
        stack.enter_context(mock.patch.object(judge_module, "polish_fixed_point",
                                              self._timed("judge polish", self._polish)))
        return stack

    def _emit(self, event: dict) -> None:
        self.events.append(event)
        self.on_event(self.events)

    def _traced_solve(self):
        recorder = self

        def solve(capped, guess, parameters, max_wall_time=math.inf, duals=None, max_restorations=None):
            log = recorder.logdir / f"{len(recorder.events)}.log"
            extra = {**capped._options.extra, "output_file": str(log), "file_print_level": 5}
            if math.isfinite(max_wall_time):
                extra["max_wall_time"] = max(float(max_wall_time), 1e-6)
            options = dataclasses.replace(capped._options, extra=extra)
            clock = _Clock(capped.nlp)
            start = time.perf_counter()
            solver = Solver(capped.nlp, options, derivatives=capped._derivatives, iteration_callback=clock)
            build_s = time.perf_counter() - start
            lam_g = lam_x = None
            if duals is not None and duals[0].shape == (capped.nlp.g.shape[0],) and duals[1].shape == guess.shape:
                lam_g, lam_x = duals
            clock.start = time.perf_counter()
            clock.arm(max_restorations, clock.start + max_wall_time if math.isfinite(max_wall_time) else math.inf)
            solution = solver.solve(guess, parameters, lam_g=lam_g, lam_x=lam_x)
            if clock.stop_status is not None and solution.status == "User_Requested_Stop":
                solution = dataclasses.replace(solution, status=clock.stop_status)
            path = ">".join(reversed([f.function for f in inspect.stack()[1:16] if f.function in PATHS]))
            iterations = parse_ipopt_log(log.read_text()) if log.exists() else {}
            stats = solver._solver.stats()  # where IPOPT's time went: derivative evaluations vs the rest
            iterations["function_s"] = {k[len("t_wall_"):]: float(v) for k, v in stats.items()
                                        if k.startswith("t_wall_")}
            recorder._emit({"kind": "solve", "sequence": recorder.sequence, "path": path, "build_s": build_s,
                            "cap_s": max_wall_time, "with_duals": lam_g is not None, "status": solution.status,
                            "success": solution.success, "iterations": solution.iterations,
                            "wall_s": solution.wall_time, "cost": solution.cost,
                            "clock": [round(t, 4) for t, _ in clock.rows],
                            "violation": [float(f"{v:.4g}") for _, v in clock.rows],
                            "repeated_iterate": [i for i, r in enumerate(clock.repeats) if r], **iterations})
            return solution
        return solve

    def _traced_search(self, request, *args, **kwargs):
        self.sequence = request.knee_sequence
        start = time.perf_counter()
        found = self._search(request, *args, **kwargs)
        self._emit({"kind": "search", "sequence": request.knee_sequence, "wall_s": time.perf_counter() - start,
                    "success": found[3].success, "warm_request": args[1] is not None if len(args) > 1 else None})
        return found

    def _traced_judge(self, *args):
        start = time.perf_counter()
        gait = self._judge(*args)
        self._emit({"kind": "judge", "sequence": gait.request.knee_sequence, "wall_s": time.perf_counter() - start,
                    "status": gait.status, "reason": gait.reason, "ipopt_success": gait.solution.success,
                    "transcription_error": gait.transcription_error})
        return gait

    def _timed(self, name, fn, least_s: float = 0.0):
        """``fn`` recording its wall time as an event ``name`` (if at least ``least_s``)."""
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                if time.perf_counter() - start >= least_s:
                    self._emit({"kind": name, "sequence": self.sequence, "wall_s": time.perf_counter() - start})
        return timed


def earlier_payload(point: dict, commit: str = EARLIER, directory: Path | None = None) -> np.ndarray | None:
    """The payload of ``point`` in the KW table at ``commit`` (None if it has none), or in
    ``directory`` (that table's ``table.warm``, e.g. exported for a run outside the repository)."""
    if directory is not None:
        path = directory / payload_name(point)
        return load_payload(path) if path.exists() else None
    done = subprocess.run(["git", "-C", str(ROOT), "show", f"{commit}:results/gaits/kneed/table.warm/"
                           f"{payload_name(point)}"], capture_output=True, check=False)
    if done.returncode != 0:
        return None
    with tempfile.NamedTemporaryFile(suffix=".npy") as f:
        f.write(done.stdout)
        f.flush()
        return load_payload(f.name)


def _point(values) -> dict:
    return {"speed_kmh": float(values[0]), "step_length_m": float(values[1]), "slope_deg": float(values[2])}


def run_point(kind: str, target: tuple, source: tuple | None, rows: list[dict], save,
              earlier_dir: Path | None = None) -> dict:
    """Solve ``target`` as the table does and trace it (``kind`` 'as-table': warm from the
    earlier table's optimum at the point; 'from-neighbour': from ``source``'s committed payload)."""
    table = read_table(TABLE_DIR / "table.csv")
    config = table_config(table, "kneed")
    point = _point(target)
    if kind == "as-table":
        warm = earlier_payload(point, directory=earlier_dir)
    else:
        path = TABLE_DIR / "table.warm" / payload_name(_point(source))
        warm = load_payload(path) if path.exists() else None
    record = {"kind": kind, "target": list(target), "source": list(source or target), "budget_s": BUDGET_S,
              "warm": warm is not None, "complete": False, "events": [], "loadavg_start": os.getloadavg()}
    rows.append(record)

    def on_event(events):
        record["events"] = events
        record["wall_s"] = time.perf_counter() - start
        record["cpu_s"] = time.process_time() - cpu
        save(rows)
    recorder = Recorder(on_event)
    start, cpu = time.perf_counter(), time.process_time()
    with recorder.patches():
        row, _ = solve_budgeted(config, BUDGET_S, point, warm)
    # a solve that an interrupt cut (CasADi turns SIGINT into this status, and the search goes on) spoils the point
    interrupted = any(e["kind"] == "solve" and e["status"] == "NonIpopt_Exception_Thrown" for e in recorder.events)
    record.update(complete=not interrupted, interrupted=interrupted, wall_s=time.perf_counter() - start,
                  cpu_s=time.process_time() - cpu,
                  status=row["status"], reason=row["reason"],
                  knee_sequence=row.get("knee_sequence"), evidence=row.get("evidence"),
                  loadavg_end=os.getloadavg())
    save(rows)
    return record


def run_cold(target: tuple, sequence: str, rows: list[dict], save) -> dict:
    """A cold search of ``target`` (``strategy.search`` from the walker's heuristic guess, the
    single-gait CLI's and the table's cold fallback), traced (no judge: its solves are
    'converged' or not)."""
    request = GaitRequest(model="kneed", speed_kmh=target[0], step_length=target[1], slope_deg=target[2],
                          method="radau5", nodes=54, knee_sequence=sequence)
    record = {"kind": "cold", "target": list(target), "source": list(target), "sequence": sequence,
              "complete": False, "events": [], "loadavg_start": os.getloadavg()}
    rows.append(record)

    def on_event(events):
        record["events"] = events
        save(rows)
    recorder = Recorder(on_event)
    recorder.sequence = sequence
    start, cpu = time.perf_counter(), time.process_time()
    with recorder.patches():
        found = strategy.search(request, refinements=0)
    record.update(complete=True, wall_s=time.perf_counter() - start, cpu_s=time.process_time() - cpu,
                  status="converged" if found[3].success else "failed", reason=found[3].status)
    save(rows)
    return record


def _triple(text: str) -> tuple[float, float, float]:
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 3:
        raise ValueError(f"a point is KMH,M,DEG, got {text!r}")
    return values


def main(argv=None) -> int:
    from bench.gaits_failures_report import markdown
    parser = argparse.ArgumentParser(prog="python -m bench.gaits_failures", description=__doc__.split("\n\n")[0])
    parser.add_argument("--as-table", action="append", default=[], metavar="KMH,M,DEG",
                        help="a point of the committed KW table, started as the table started it: warm from the "
                             "earlier table's optimum there (km/h, m, deg)")
    parser.add_argument("--from-neighbour", action="append", default=[], metavar="KMH,M,DEG:KMH,M,DEG",
                        help="TARGET:SOURCE: a point warm from a solved neighbour's committed payload")
    parser.add_argument("--cold", action="append", default=[], metavar="KMH,M,DEG:SEQUENCE",
                        help="a cold search of that point with that knee sequence (Radau-5, 54 intervals)")
    parser.add_argument("--out", type=Path, default=OUT.with_suffix(".json"),
                        help="the JSON the points are added to (default results/bench/gaits_failures.json); "
                             "the report is written beside it as .md")
    parser.add_argument("--earlier-dir", type=Path, default=None,
                        help=f"the earlier table's table.warm directory (default: read from git at {EARLIER})")
    parser.add_argument("--report", action="store_true", help="write the .md report from the json")
    parser.add_argument("--compare", type=Path, default=None,
                        help="with --report: a JSON of the same points traced with the code before a change, "
                             "reported side by side")
    args = parser.parse_args(argv)
    try:
        jobs = [("as-table", _triple(t), None) for t in args.as_table]
        for text in args.from_neighbour:
            parts = text.split(":")
            if len(parts) != 2:
                raise ValueError(f"--from-neighbour is TARGET:SOURCE, got {text!r}")
            jobs.append(("from-neighbour", _triple(parts[0]), _triple(parts[1])))
        for text in args.cold:
            point, _, sequence = text.partition(":")
            if sequence not in ("strike-release", "bent-contact", "free", "strike"):
                raise ValueError(f"--cold is KMH,M,DEG:SEQUENCE, got {text!r}")
            jobs.append(("cold", _triple(point), sequence))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not (jobs or args.report):
        print("error: give --as-table, --from-neighbour and/or --report", file=sys.stderr)
        return 2
    path = args.out
    rows = json.loads(path.read_text()) if path.exists() else []

    def save(current):
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(current, default=float))
    for kind, target, source in jobs:
        rows = [r for r in rows if (r["kind"], tuple(r["target"])) != (kind, target)]
        record = (run_cold(target, source, rows, save) if kind == "cold"
                  else run_point(kind, target, source, rows, save, args.earlier_dir))
        print(f"{kind} {target}: {record['status']} in {record['wall_s']:.1f} s", file=sys.stderr)
    if args.report:
        with atomic_path(path.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(rows, json.loads(args.compare.read_text()) if args.compare else None))
    return 0


if __name__ == "__main__":
    sys.exit(main())
