"""Where the time of Kneed Walker table points goes, before and after the solver reuse of
this change, side by side in one process (so the ratio holds under any load).

The table's configuration (strike-release, Radau-5 on 54 intervals): a solved neighbour
(5.0 km/h, 0.7 m, level; cold search, not timed), then points warm-started from it as a
table does: first on a new slope (5.0 km/h, 0.7 m, 2.15 deg), then the next speed on that
slope (5.5 km/h). Each point is split into build (NLP and IPOPT instance), solve (IPOPT,
with its iterations) and judge (re-simulation of the transcription's x0, refinement to the
exact orbit, Floquet multipliers from the integrator's sensitivities):

* before: the code path at the start of this change: a solver per slope, built with the
  slope in the model (every new slope, and every intermediate slope of a continuation,
  built anew; points on the same slope shared it), the warm start from the neighbour's
  iterate alone, no knee-limit margin;
* after: one slope-parametric solver built once per process for every slope
  (``problems.gaits.strategy.cached_solver``; its one-time build is reported apart), the
  warm start with the neighbour's multipliers, the knee-limit margin on.

``python -m bench.gaits --split`` runs this and stores it in gaits.json/.md.
"""

from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from ocp.hybrid import build_step_nlp
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import Solver, SolverOptions
from problems.gaits.judge import judge
from problems.gaits.request import GaitRequest, targets
from problems.gaits.step import step_problem
from problems.gaits.strategy import WARM_OPTIONS, cached_solver, nlp_parameters, search

NEIGHBOUR = GaitRequest(model="kneed", slope_deg=0.0, speed_kmh=5.0, step_length=0.7, method="radau5", nodes=54,
                        knee_sequence="strike-release")
POINTS = ((5.0, 2.15), (5.5, 2.15))
"""(km/h, deg) of the points timed after the neighbour, in table order (0.7 m)."""
OPTIONS = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))


def _timed(fn, *args, **kwargs):
    start = time.perf_counter()
    value = fn(*args, **kwargs)
    return value, time.perf_counter() - start


def _record(label: str, request: GaitRequest, build: float, solution, judged) -> dict:
    return dict(configuration=label, speed_kmh=request.speed_kmh, slope_deg=request.slope_deg, build_s=build,
                solve_s=solution.wall_time, iterations=solution.iterations, ipopt_status=solution.status,
                judge_s=judged[1], total_s=build + solution.wall_time + judged[1], status=judged[0].status,
                cost=solution.cost, transcription_error=judged[0].transcription_error,
                resim_error=judged[0].resim_error)


def run_split() -> dict:
    """The neighbour (untimed cold search), then each point before and after."""
    _, _, problem, seed = search(NEIGHBOUR, refinements=0)
    if not seed.success:
        raise RuntimeError(f"the neighbour did not solve ({seed.status})")
    rows = []
    before_solvers: dict[float, Solver] = {}
    for speed, slope in POINTS:
        request = dataclasses.replace(NEIGHBOUR, speed_kmh=speed, slope_deg=slope)
        model = request.build_model()
        old = dataclasses.replace(step_problem(request, model, request.intervals), limit_margin=0.0)
        build = 0.0
        if slope not in before_solvers:
            before_solvers[slope], build = _timed(Solver, build_step_nlp(old), OPTIONS, expand=True)
        solution = before_solvers[slope].solve(seed.w, np.array(targets(request)))
        rows.append(_record("before", request, build, solution, _timed(judge, request, model, old, solution)))
    # what the process built once (for the neighbour's search already): the NLP and its derivatives
    parametric = dataclasses.replace(problem, slope_parameter=True)
    _, one_time = _timed(lambda: exact_derivatives(build_step_nlp(parametric)))
    for speed, slope in POINTS:
        request = dataclasses.replace(NEIGHBOUR, speed_kmh=speed, slope_deg=slope)
        # the first point builds only the IPOPT instance of the warm option set (derivatives shared)
        (new, solver), build = _timed(cached_solver, request, request.intervals, OPTIONS)
        solution = solver.solve(seed.w, nlp_parameters(request), duals=(seed.lam_g, seed.lam_x))
        rows.append(_record("after", request, build, solution, _timed(judge, request, new.model, new, solution)))
    return dict(neighbour=dataclasses.asdict(NEIGHBOUR), rows=rows, after_one_time_build_s=one_time,
                loadavg=os.getloadavg())


def split_markdown(split: dict) -> list[str]:
    """The split as a markdown table."""
    lines = ["", "## Table points, before and after the solver reuse (issue 16 item 3)", "",
             "Strike-release, Radau-5 54, warm-started from the solved 5.0 km/h 0.7 m level point as the table does "
             f"(`python -m bench.gaits --split`; load average {split['loadavg'][0]:.1f}, both configurations in one "
             "process). Before: a solver per slope, iterate-only warm start, no knee-limit margin. After: one "
             "slope-parametric NLP per process whose exact derivatives are built once (here for the neighbour's "
             f"search; rebuilt for timing: {split.get('after_one_time_build_s') or 0:.2f} s) and shared by every "
             "option set (the first point's build is its warm-option IPOPT instance), warm start with the "
             "neighbour's multipliers, margin on. Judge: re-simulation, refinement, Floquet.", "",
             "| configuration | km/h | deg | build s | solve s (iterations) | judge s | total s | status | cost | "
             "transcription error |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in split["rows"]:
        lines.append(f"| {r['configuration']} | {r['speed_kmh']:.1f} | {r['slope_deg']:g} | {r['build_s']:.2f} | "
                     f"{r['solve_s']:.2f} ({r['iterations']}) | {r['judge_s']:.2f} | {r['total_s']:.2f} | "
                     f"{r['status']} | {r['cost']:.6g} | {r['transcription_error']:.1e} |")
    return lines
