"""Where the time of Kneed Walker table points goes, before and after the solver reuse of
this change, side by side in one process (so the ratio holds under any load).

The table's configuration (strike-release, Radau-5 on 54 intervals): a solved neighbour
(5.0 km/h, 0.7 m, level; cold search, not timed), then points warm-started from it as a
table does: first on a new slope (5.0 km/h, 0.7 m, 2.15 deg), then the next speed on that
slope (5.5 km/h). Each point is split into build (NLP and IPOPT instance), solve (IPOPT,
with its iterations) and judge (re-simulation of the transcription's x0, refinement to the
exact orbit, Floquet multipliers from the integrator's sensitivities). The judge's parts are
timed again apart right after it, on the same states (``judge_parts``): re-simulate (one
adaptive stride from the transcription's x0), Floquet (the stride Jacobian from the
integrator's sensitivities on the held-limit subspace at the transcription's x0, where
the judge's polish takes it, and its eigenvalues) and refine (the rest of the judge: the
chord-Newton strides of the polish, whose Jacobian is the Floquet one):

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
from ocp.stride import floquet_multipliers, held_limit_rows, stride, stride_jacobian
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


def judge_parts(model, gait, judge_s: float) -> dict:
    """The judge's time split (s): ``resim_s`` one stride from the transcription's x0,
    ``floquet_s`` the sensitivity Jacobian there on the held-limit subspace
    and its eigenvalues (0 for a gait the judge did not refine: it has no multipliers),
    ``refine_s`` the rest of ``judge_s``, each measured again apart on the same states."""
    x_ocp = np.asarray(gait.solution.values["X0"])[0]
    p = np.asarray(gait.solution.values["P"]).ravel()
    horizon = dict(t_max=3 * gait.period + 1.0)
    _, resim_s = _timed(stride, model, x_ocp, p, **horizon)
    floquet_s = 0.0
    if gait.floquet.size:
        _, floquet_s = _timed(lambda: floquet_multipliers(stride_jacobian(
            model, x_ocp, p, constraints=held_limit_rows(model, x_ocp), **horizon)))
    return dict(resim_s=resim_s, floquet_s=floquet_s, refine_s=max(judge_s - resim_s - floquet_s, 0.0))


def _record(label: str, request: GaitRequest, build: float, solution, judged, model) -> dict:
    return dict(configuration=label, speed_kmh=request.speed_kmh, slope_deg=request.slope_deg, build_s=build,
                solve_s=solution.wall_time, iterations=solution.iterations, ipopt_status=solution.status,
                judge_s=judged[1], **judge_parts(model, judged[0], judged[1]),
                total_s=build + solution.wall_time + judged[1], status=judged[0].status,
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
        rows.append(_record("before", request, build, solution, _timed(judge, request, model, old, solution), model))
    # what the process built once (for the neighbour's search already): the NLP and its derivatives
    parametric = dataclasses.replace(problem, slope_parameter=True)
    _, one_time = _timed(lambda: exact_derivatives(build_step_nlp(parametric)))
    for speed, slope in POINTS:
        request = dataclasses.replace(NEIGHBOUR, speed_kmh=speed, slope_deg=slope)
        # the first point builds only the IPOPT instance of the warm option set (derivatives shared)
        (new, solver), build = _timed(cached_solver, request, request.intervals, OPTIONS)
        solution = solver.solve(seed.w, nlp_parameters(request), duals=(seed.lam_g, seed.lam_x))
        rows.append(_record("after", request, build, solution, _timed(judge, request, new.model, new, solution),
                           new.model))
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
             "neighbour's multipliers, margin on. Judge: re-simulation, refinement, Floquet; its parts timed again "
             "apart on the same states (`bench.gaits_split.judge_parts`): re-simulate = one stride from the "
             "transcription's x0, Floquet = sensitivity Jacobian and eigenvalues, refine = the rest.", "",
             "| configuration | km/h | deg | build s | solve s (iterations) | re-simulate s | refine s | Floquet s "
             "| judge s | total s | status | cost | transcription error |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in split["rows"]:
        parts = (f"{r['resim_s']:.2f} | {r['refine_s']:.2f} | {r['floquet_s']:.2f}" if "resim_s" in r
                 else "- | - | -")
        lines.append(f"| {r['configuration']} | {r['speed_kmh']:.1f} | {r['slope_deg']:g} | {r['build_s']:.2f} | "
                     f"{r['solve_s']:.2f} ({r['iterations']}) | {parts} | {r['judge_s']:.2f} | {r['total_s']:.2f} | "
                     f"{r['status']} | {r['cost']:.6g} | {r['transcription_error']:.1e} |")
    return lines
