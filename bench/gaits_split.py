"""Where the time of one Kneed Walker table point goes, before and after issue 16.

One point of the main KW table (knee sequence strike-release, level ground, 5.5 km/h,
0.7 m) warm-started from its solved neighbour (5.0 km/h, 0.7 m) as the table does, split
into build (NLP and IPOPT instance), solve (IPOPT), re-simulate (one adaptive step from
the transcription's first state) and Floquet (the stride map's Jacobian):

* before: Hermite-Simpson on 90 intervals, the MX graph evaluated in the CasADi VM, a
  solver built for the point, the Jacobian by central differences (2 n re-simulations):
  the code path of the table committed before this change;
* after: Radau collocation of degree 5 on 54 intervals (as the committed table), the graph
  expanded to scalar operations, the solver built once per process and reused (the build
  is shown once, and as 0 for the next point, which reuses it), the Jacobian from the
  integrator's sensitivities (one simulation).

The neighbour is solved first (not timed): cold on the 'before' mesh, then on the
'after' mesh from that solution. Timings are wall-clock seconds of one
process; ``python -m bench.gaits --split`` runs this and stores it in gaits.json/.md.
"""

from __future__ import annotations

import dataclasses
import os
import time

import numpy as np

from ocp.hybrid import build_step_nlp, resample_guess
from ocp.solve import Solver, SolverOptions
from ocp.stride import held_limit_rows, stride, stride_jacobian
from problems.gaits.judge import RESIM_STEPS_PER_PERIOD
from problems.gaits.request import GaitRequest, targets
from problems.gaits.step import step_problem
from problems.gaits.strategy import WARM_OPTIONS, cached_solver, nlp_parameters, search

NEIGHBOUR = GaitRequest(model="kneed", slope_deg=0.0, speed_kmh=5.0, step_length=0.7, knee_sequence="strike-release")
POINTS = (5.5, 4.5)
"""Speeds (km/h) of the points timed after the neighbour: the second shows the reuse."""
CONFIGURATIONS = {"before": dict(method="hermite-simpson", nodes=90, expand=False, jacobian="differences"),
                  "after": dict(method="radau5", nodes=54, expand=True, jacobian="sensitivity")}


def _timed(fn, *args, **kwargs):
    start = time.perf_counter()
    value = fn(*args, **kwargs)
    return value, time.perf_counter() - start


def split_point(label: str, warm: np.ndarray, speed_kmh: float) -> dict:
    """The four parts of one warm-started point in configuration ``label``."""
    config = CONFIGURATIONS[label]
    request = dataclasses.replace(NEIGHBOUR, speed_kmh=speed_kmh, method=config["method"], nodes=config["nodes"])
    model = request.build_model()
    options = SolverOptions(max_iter=300)
    warm_options = dataclasses.replace(options, extra={**WARM_OPTIONS})
    if config["expand"]:
        (problem, solver), build = _timed(cached_solver, request, request.intervals, warm_options)
    else:
        def fresh():
            problem = step_problem(request, model, request.intervals)
            return problem, Solver(build_step_nlp(problem), warm_options)
        (problem, solver), build = _timed(fresh)
    parameters = nlp_parameters(request) if config["expand"] else np.array(targets(request))
    solution, solve = _timed(solver.solve, warm, parameters)
    values = solution.values
    x_ocp, p = np.asarray(values["X0"])[0], np.asarray(values["P"]).ravel()
    period = float(np.asarray(values["duration"]).squeeze())
    horizon = dict(t_max=3 * period + 1.0, max_step=period / RESIM_STEPS_PER_PERIOD)
    first, resim = _timed(stride, model, x_ocp, p, **horizon)
    jacobian, floquet = _timed(stride_jacobian, model, x_ocp, p, constraints=held_limit_rows(model, x_ocp),
                               method=config["jacobian"], **horizon)
    multipliers = np.sort(np.abs(np.linalg.eigvals(jacobian)))[::-1]
    return dict(configuration=label, speed_kmh=speed_kmh, **{k: v for k, v in config.items()},
                build_s=build, solve_s=solve, resimulate_s=resim, floquet_s=floquet,
                total_s=build + solve + resim + floquet, iterations=solution.iterations, status=solution.status,
                cost=solution.cost, transcription_error=float(np.max(np.abs(first.x_plus - x_ocp))),
                max_floquet=float(multipliers[0]), variables=int(solver.nlp.w.shape[0]))


def run_split() -> dict:
    """The neighbour (untimed: cold on the 'before' mesh, then the 'after' mesh from it),
    then the points of each configuration side by side."""
    rows, seeds, previous = [], {}, None
    for label, config in CONFIGURATIONS.items():
        neighbour = dataclasses.replace(NEIGHBOUR, method=config["method"], nodes=config["nodes"])
        model = neighbour.build_model()
        problem = step_problem(neighbour, model, neighbour.intervals)
        if previous is None:
            _, _, seed_problem, seed = search(neighbour)   # may end on a refined mesh
        else:
            _, solver = cached_solver(neighbour, neighbour.intervals, SolverOptions())
            seed_problem, seed = problem, solver.solve(
                solver.nlp.layout.pack(resample_guess(*previous, problem)), nlp_parameters(neighbour))
        if not seed.success:
            raise RuntimeError(f"{label}: the neighbour did not solve ({seed.status})")
        previous = (seed_problem, seed.values)
        seeds[label] = build_step_nlp(problem).layout.pack(resample_guess(seed_problem, seed.values, problem))
    for label in CONFIGURATIONS:
        for speed in POINTS:
            rows.append(split_point(label, seeds[label], speed))
    return dict(neighbour=dataclasses.asdict(NEIGHBOUR), rows=rows, loadavg=os.getloadavg())


def split_markdown(split: dict) -> list[str]:
    """The split as a markdown table."""
    lines = ["", "## One table point, before and after (issue 16 item 3)", "",
             "Strike-release, level, warm-started from the solved 5.0 km/h 0.7 m point (`python -m bench.gaits --split`; "
             f"load average {split['loadavg'][0]:.1f}). Build: NLP + IPOPT instance (after: built once per process, "
             "so the second point's build is the reuse); re-simulate: one adaptive step from the transcription's x0; "
             "Floquet: the stride Jacobian (before: central differences, after: integrator sensitivities).", "",
             "| configuration | km/h | build s | solve s (iterations) | re-simulate s | Floquet s | total s | "
             "transcription error | max abs multiplier |", "|---|---|---|---|---|---|---|---|---|"]
    for r in split["rows"]:
        lines.append(f"| {r['configuration']}: {r['method']} {r['nodes']}, {r['jacobian']} | {r['speed_kmh']:.1f} | "
                     f"{r['build_s']:.2f} | {r['solve_s']:.2f} ({r['iterations']}) | {r['resimulate_s']:.2f} | "
                     f"{r['floquet_s']:.2f} | {r['total_s']:.2f} | {r['transcription_error']:.1e} | "
                     f"{r['max_floquet']:.3g} |")
    return lines
