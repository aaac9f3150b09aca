"""Two speed-ups of issue 16 item 3, before and after side by side:

* **fast path**: a single search from a stored optimum and its multipliers (what the CLI
  does at a point of a table whose payload carries them), each in a fresh process:
  before, the warm solve on derivatives of the expanded (scalar) graph, which take ~10 s
  to build; after, ``strategy.search(fast_first=True)``: first on derivatives of the
  unexpanded MX graph (~2.4 s to build, slower per iteration, at most
  ``strategy.FAST_MAX_ITER`` iterations). Split into imports, search (build and IPOPT)
  and judge (re-simulation, refinement onto the exact orbit, Floquet multipliers), in
  wall and CPU seconds.
* **wall-time cap** of a warm solve of an infeasible point: before, an IPOPT iteration
  callback; after, IPOPT's own ``max_wall_time`` (``strategy.CappedSolver``). Both are
  checked once per iteration; a failing solve's last iterations can be slow.

The stored optimum: the Kneed Walker, strike-release, Radau-5 on 54 intervals, 5 km/h,
0.7 m, solved at +2.15 deg warm from the committed table's stored optimum there, then
continued to +2.7 deg (both kept with their multipliers); the infeasible point is +2.95
deg from the +2.7 deg optimum. ``python -m bench.gaits --fast`` runs this.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SEQUENCE = "strike-release"
POINT = dict(speed_kmh=5.0, step_length=0.7)
SEED_SLOPE, STORED_SLOPE, INFEASIBLE_SLOPE = 2.15, 2.7, 2.95
CAP_S = 20.0
"""Wall-time cap (s) of the infeasible solve."""
TABLE = Path(__file__).resolve().parents[1] / "results" / "gaits" / "kneed" / "table.csv"


def _request(slope: float):
    from problems.gaits.request import GaitRequest
    return GaitRequest(model="kneed", slope_deg=slope, knee_sequence=SEQUENCE, method="radau5", nodes=54, **POINT)


def _stored_seed():
    """(w, (lam_g, lam_x)) at +2.7 deg: the table's stored +2.15 deg optimum re-solved, then continued."""
    from problems.gaits.stored import read_table, stored_iterate, table_config
    from problems.gaits.strategy import search
    table = read_table(TABLE)
    config = table_config(table, "kneed")
    row = next(k for k in range(len(table["status"])) if (table["speed_kmh"][k], table["step_length_m"][k],
                                                          table["slope_deg"][k]) == (5.0, 0.7, SEED_SLOPE))
    request, w = stored_iterate(TABLE.with_suffix(".warm"), table, row, config)
    if request.knee_sequence != SEQUENCE:
        raise RuntimeError(f"the table's {SEED_SLOPE} deg point is {request.knee_sequence}, not {SEQUENCE}")
    solution = None
    for slope in (SEED_SLOPE, STORED_SLOPE):
        duals = None if solution is None else (solution.lam_g, solution.lam_x)
        solution = search(_request(slope), w, None, cold_fallback=False, refinements=0, warm_duals=duals)[3]
        if not solution.success:
            raise RuntimeError(f"the seed did not solve at {slope} deg ({solution.status})")
        w = solution.w
    return solution


def worker(path: str, fast: bool) -> dict:
    """In a fresh process: the search from the stored optimum at ``path`` and its judge."""
    start_cpu, start = time.process_time(), time.perf_counter()
    from problems.gaits.judge import judge
    from problems.gaits.strategy import search
    imported = time.perf_counter()
    stored = np.load(path)
    found = search(_request(STORED_SLOPE), stored["w"], None, cold_fallback=False, refinements=0,
                   warm_duals=(stored["lam_g"], stored["lam_x"]), fast_first=fast)
    searched = time.perf_counter()
    gait = judge(*found)
    end = time.perf_counter()
    return dict(path="fast_first" if fast else "expanded", imports_s=imported - start, search_s=searched - imported,
                ipopt_s=gait.solution.wall_time, iterations=gait.solution.iterations, judge_s=end - searched,
                total_s=end - start, cpu_s=time.process_time() - start_cpu, status=gait.status,
                cost=gait.solution.cost, transcription_error=gait.transcription_error)


def _in_fresh_process(path: str, fast: bool) -> dict:
    code = f"import json, bench.gaits_fast as b; print(json.dumps(b.worker({path!r}, {fast!r})))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                          cwd=Path(__file__).resolve().parents[1])
    return json.loads(done.stdout.strip().splitlines()[-1])


def _capped(seed, use_callback: bool) -> dict:
    """The infeasible warm solve capped at ``CAP_S``, by callback (before) or by IPOPT (after)."""
    from ocp.solve import IterationCallback, Solver, SolverOptions
    from problems.gaits.strategy import WARM_OPTIONS, cached_solver, nlp_parameters

    class Deadline(IterationCallback):
        """The cap of the code before: IPOPT is asked to stop at the first iteration after ``deadline``."""

        def __init__(self, n_x, n_g, n_p):
            IterationCallback.__init__(self, n_x, n_g, n_p)
            self.deadline = math.inf
            self.construct("deadline", {})

        def eval(self, arg):
            return [1 if time.perf_counter() > self.deadline else 0]

    request = _request(INFEASIBLE_SLOPE)
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    _, capped = cached_solver(request, request.intervals, options)
    if use_callback:
        clock = Deadline(capped.nlp.w.shape[0], capped.nlp.g.shape[0], capped.nlp.parameters.shape[0])
        solver = Solver(capped.nlp, options, derivatives=capped._derivatives, iteration_callback=clock)
        clock.deadline = time.perf_counter() + CAP_S
        solution = solver.solve(seed.w, nlp_parameters(request), lam_g=seed.lam_g, lam_x=seed.lam_x)
    else:
        solution = capped.solve(seed.w, nlp_parameters(request), CAP_S, (seed.lam_g, seed.lam_x))
    return dict(cap=("iteration callback" if use_callback else "IPOPT max_wall_time"), cap_s=CAP_S,
                wall_s=solution.wall_time, iterations=solution.iterations, ipopt_status=solution.status)


def run_fast() -> dict:
    """Both parts; the fresh-process searches alternate before/after twice."""
    seed = _stored_seed()
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "stored.npz")
        np.savez(path, w=seed.w, lam_g=seed.lam_g, lam_x=seed.lam_x)
        searches = [_in_fresh_process(path, fast) for fast in (False, True, False, True)]
    caps = [_capped(seed, use_callback) for use_callback in (True, False)]
    return dict(point=dict(POINT, knee_sequence=SEQUENCE, stored_slope_deg=STORED_SLOPE,
                           infeasible_slope_deg=INFEASIBLE_SLOPE), searches=searches, caps=caps,
                loadavg=os.getloadavg())


def fast_markdown(result: dict) -> list[str]:
    p = result["point"]
    lines = ["", "## Fast path and wall-time caps (issue 16 item 3)", "",
             f"Kneed Walker {p['knee_sequence']}, Radau-5 54, {p['speed_kmh']:g} km/h, {p['step_length']:g} m "
             f"(`python -m bench.gaits --fast`, load average {result['loadavg'][0]:.1f} at the end). Re-solve at "
             f"+{p['stored_slope_deg']:g} deg from its stored optimum and multipliers, each in a fresh process:", "",
             "| path | imports s | search s (IPOPT s, iterations) | judge s | total s | CPU s | status | cost |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["searches"]:
        lines.append(f"| {r['path']} | {r['imports_s']:.1f} | {r['search_s']:.1f} ({r['ipopt_s']:.1f}, "
                     f"{r['iterations']}) | {r['judge_s']:.1f} | {r['total_s']:.1f} | {r['cpu_s']:.1f} | "
                     f"{r['status']} | {r['cost']:.7g} |")
    lines += ["", f"An infeasible warm solve (+{p['infeasible_slope_deg']:g} deg from the +{p['stored_slope_deg']:g} "
              "deg optimum) under a wall-time cap:", "",
              "| cap | cap s | wall s | iterations | IPOPT status |", "|---|---|---|---|---|"]
    for r in result["caps"]:
        lines.append(f"| {r['cap']} | {r['cap_s']:.0f} | {r['wall_s']:.1f} | {r['iterations']} | {r['ipopt_status']} |")
    return lines
