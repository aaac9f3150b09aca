"""The most stable gait within a cost budget: minimise the largest |Floquet multiplier|
subject to cost <= (1 + budget) * optimal cost, at fixed slope, speed and step length.

The efficient gait of thesis (4.9)-(4.10) is typically unstable (see
:mod:`problems.gaits.stability`); paying a little more effort may buy stability. The
multipliers are not smooth functions of the NLP's variables (eigenvalues of a stride-map
Jacobian that itself comes from re-simulations), so this is a two-level search:

* outer: a compass (pattern) search over a few *stabilising gains* (default the
  stance-knee stiffness kK1 and the torso gains kTo, dTo), in log scale: each trial
  multiplies one gain by ``2 ** +-step``; an improving trial is kept, and after a sweep
  without improvement the step is halved;
* inner: with those gains fixed, the remaining controls and the initial state are
  re-optimised for the thesis cost (warm start from the best gait so far), and the gait is
  judged by re-simulation (:func:`problems.gaits.judge.judge`);
* merit of a trial: its max |multiplier| if it is solved and within budget, else
  infinite. The optimum itself is the first point, so the result is never less stable
  nor over budget.

``python -m problems.gaits.stable_search --slope 0 --speed 5 --step-length 0.7 --budget 0.1``
prints every trial and saves it to DIR/trials.json as it is evaluated (an interrupted
search keeps its trials), then writes the most stable gait found to DIR/gait.h5 and the
summary to DIR/search.json (exit 0 when it is solved, 1 otherwise, 2 for bad input). The
optimum starts from the committed table's stored optimum nearest the request
(``--table``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ocp.stride import NoHeelStrike
from problems.common.atomic import atomic_path
from problems.common.cli import FAILED, Parser, fail, output_dir_problem
from problems.gaits.candidates import find_gait
from problems.gaits.floquet_check import power_iteration
from problems.gaits.gait_file import write_gait
from problems.gaits.judge import Gait
from problems.gaits.limit_cycles import horizon
from problems.gaits.request import GaitRequest
from problems.gaits.stability import max_multiplier as stride_max_multiplier
from problems.gaits.stored import nearest_start
from problems.gaits.walkers import KNEE_SEQUENCES

DEFAULT_GAINS = ("kK1", "kTo", "dTo")
DEFAULT_TABLE = Path("results/gaits/kneed/table.csv")
"""The committed main Kneed Walker table (relative to the working directory)."""
SMALLEST_GAIN = 1e-3
"""A gain at (or near) zero starts its log-scale search from this value."""


@dataclass(frozen=True)
class Trial:
    """One evaluated gait of the search: its fixed gains, status, cost and max |multiplier|."""

    gains: dict[str, float]
    status: str
    cost: float
    max_multiplier: float
    within_budget: bool

    @property
    def merit(self) -> float:
        return self.max_multiplier if self.status == "solved" and self.within_budget else math.inf


@dataclass(frozen=True)
class StableSearch:
    """Result: the optimal gait, the most stable gait within budget, and every trial."""

    optimum: Gait
    best: Gait
    budget: float
    trials: tuple[Trial, ...]


MERITS = ("iteration", "differences")
"""How a trial's stability is measured: 'iteration', the growth per step of a small
perturbation under the exact stride map (:func:`problems.gaits.floquet_check.power_iteration`:
what the walker does; right where the stride map has a kink), or 'differences', the
largest |multiplier| of the central-difference Jacobian (at a kink the Jacobian of
neither side: on the 5 km/h, 0.7 m, -2.15 deg table gait 1.479 against a growth of 1.624)."""


def max_multiplier(gait: Gait, merit: str = "iteration") -> float:
    """Largest |Floquet multiplier| of a solved gait at its exact x0 by ``merit``
    (``MERITS``); infinite for an unsolved one or when a perturbed step falls."""
    if gait.status != "solved":
        return math.inf
    model = gait.request.build_model()
    p = model.control_vector(gait.controls)
    options = horizon(gait.period)
    try:
        if merit == "iteration":
            growth = power_iteration(model, gait.x0, p, ITERATION_SIZE, **options)["estimate"]
            return growth if math.isfinite(growth) else math.inf
        return stride_max_multiplier(model, gait.x0, p, **options)
    except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError):
        return math.inf


ITERATION_SIZE = 1e-6
"""Size of the perturbation iterated by the 'iteration' merit (1e-4 and 1e-6 gave the
same growth, 1.624, on the 5 km/h, 0.7 m, -2.15 deg table gait)."""


def most_stable_within_budget(request: GaitRequest, budget: float, gains: Sequence[str] = DEFAULT_GAINS,
                              evaluations: int = 24, initial_step: float = 1.0, min_step: float = 0.125,
                              on_trial: Callable[[Trial], None] | None = None,
                              start: tuple[np.ndarray, GaitRequest] | None = None,
                              merit: str = "iteration") -> StableSearch:
    """The compass search of the module docstring from the optimum of ``request`` (a
    concrete request with speed and step-length targets and one knee sequence), at most
    ``evaluations`` inner solves after the optimum; ``budget`` b >= 0 is the allowed
    relative cost increase. ``start`` (iterate, the request it solved), e.g. a gait
    table's stored optimum, warm-starts the optimum's search (else it is searched cold).
    ``merit``: how stability is measured (``MERITS``)."""
    if not budget >= 0:
        raise ValueError(f"the cost budget must be >= 0, got {budget}")
    if request.limit_cycle:
        raise ValueError("a stable-gait search needs speed and step-length targets")
    unknown = [g for g in gains if g not in request.walker.control_bounds]
    if unknown or not gains:
        raise ValueError(f"unknown or no gain(s) {unknown}; choose from {sorted(request.walker.control_bounds)}")
    optimum = find_gait(request) if start is None else find_gait(request, warm=start[0], warm_request=start[1])
    if optimum.status != "solved":
        raise RuntimeError(f"the optimal gait was not found: {optimum.reason}")
    limit = (1 + budget) * optimum.solution.cost
    values = {g: max(optimum.controls[g], SMALLEST_GAIN) for g in gains}
    trials = [_trial(optimum, values, limit, merit)]
    if on_trial is not None:
        on_trial(trials[0])
    best, best_trial, step = optimum, trials[0], initial_step
    while len(trials) <= evaluations and step >= min_step:
        improved = False
        for name in gains:
            for sign in (1, -1):
                if len(trials) > evaluations:
                    break
                candidate = {**best_trial.gains, name: _clip(request, name, best_trial.gains[name] * 2.0 ** (sign * step))}
                if candidate == best_trial.gains:
                    continue
                trial_request = dataclasses.replace(request, fixed_controls={**request.fixed_controls, **candidate})
                gait = find_gait(trial_request, warm=best.solution.w, warm_request=best.request, cold_fallback=False)
                trial = _trial(gait, candidate, limit, merit)
                trials.append(trial)
                if on_trial is not None:
                    on_trial(trial)
                if trial.merit < best_trial.merit:
                    best, best_trial, improved = gait, trial, True
        if not improved:
            step /= 2
    return StableSearch(optimum, best, budget, tuple(trials))


def _trial(gait: Gait, gains: dict[str, float], limit: float, merit: str) -> Trial:
    cost = float(gait.solution.cost)
    return Trial(dict(gains), gait.status, cost, max_multiplier(gait, merit), cost <= limit)


def _clip(request: GaitRequest, name: str, value: float) -> float:
    lo, hi = request.walker.control_bounds[name]
    return float(min(max(value, lo, SMALLEST_GAIN), hi))


def trial_line(trial: Trial) -> str:
    gains = ", ".join(f"{k}={v:.4g}" for k, v in trial.gains.items())
    return (f"{gains}: {trial.status}, cost {trial.cost:.5g}{'' if trial.within_budget else ' (over budget)'}, "
            f"max |multiplier| {trial.max_multiplier:.4g}")


def parser() -> Parser:
    p = Parser(prog="python -m problems.gaits.stable_search",
                                description="The most stable Kneed Walker gait within a cost budget (see the module docstring).")
    p.add_argument("--slope", type=float, default=0.0, help="ground slope in degrees, positive uphill (default 0)")
    p.add_argument("--speed", type=float, default=5.0, help="target speed in km/h (default 5)")
    p.add_argument("--step-length", type=float, default=0.7, help="target step length in m (default 0.7)")
    p.add_argument("--knee-sequence", choices=sorted(KNEE_SEQUENCES), default="strike-release",
                   help="knee-limit modes over the step (default strike-release, the thesis's family)")
    p.add_argument("--budget", type=float, default=0.1,
                   help="allowed relative cost increase b: cost <= (1 + b) * optimal cost (default 0.1)")
    p.add_argument("--gains", default=",".join(DEFAULT_GAINS),
                   help=f"comma-separated controls the search moves (default {','.join(DEFAULT_GAINS)})")
    p.add_argument("--merit", choices=MERITS, default="iteration",
                   help="stability measure: growth per step of a perturbation under the stride map (iteration, "
                        "default) or the central-difference Jacobian's largest |multiplier| (differences)")
    p.add_argument("--evaluations", type=int, default=24, help="largest number of inner solves (default 24)")
    p.add_argument("--nodes", type=int, default=0, help="collocation intervals over the step (default: the walker's)")
    p.add_argument("--table", default=str(DEFAULT_TABLE),
                   help=f"gait table (table.csv) whose stored optimum of the same knee sequence nearest to the "
                        f"request warm-starts the optimum (default {DEFAULT_TABLE} when it exists; 'none': cold)")
    p.add_argument("--out", type=Path, default=Path("stable_gait"), help="output directory (default stable_gait)")
    return p


def table_start(table: str, request: GaitRequest) -> tuple[str, tuple[np.ndarray, GaitRequest] | None]:
    """(description, warm start) for ``request`` from ``table`` ('none': no table; a
    missing default table or a table that cannot serve the request: a cold start)."""
    path = Path(table)
    if table == "none" or not path.exists():
        if table not in ("none", str(DEFAULT_TABLE)):
            raise ValueError(f"--table {table}: no such file")
        return "cold start", None
    found = nearest_start(path, request)
    if found is None or request.knee_sequence not in found[1]:
        return f"cold start ({path} has no stored {request.knee_sequence} optimum that can serve the request)", None
    return f"warm start from {found[0]}", found[1][request.knee_sequence]


def _write_json(path: Path, data: dict) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=1))


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.evaluations < 1:
        fail(f"--evaluations must be >= 1, got {args.evaluations}")
    if problem := output_dir_problem(args.out):
        fail(problem)
    try:
        request = GaitRequest(model="kneed", slope_deg=args.slope, speed_kmh=args.speed, step_length=args.step_length,
                              knee_sequence=args.knee_sequence, nodes=args.nodes)
        gains = tuple(g.strip() for g in args.gains.split(",") if g.strip())
        described, start = table_start(args.table, request)
        print(f"optimum: {described}", flush=True)
        header = {"request": {"slope_deg": args.slope, "speed_kmh": args.speed, "step_length_m": args.step_length,
                              "knee_sequence": args.knee_sequence, "gains": list(gains),
                              "evaluations": args.evaluations, "budget": args.budget, "merit": args.merit},
                  "start": described}
        args.out.mkdir(parents=True, exist_ok=True)
        trials: list[Trial] = []

        def on_trial(trial: Trial) -> None:
            # every trial is printed and saved at once: an interrupted search keeps its trials
            print(trial_line(trial), flush=True)
            trials.append(trial)
            _write_json(args.out / "trials.json", {**header, "trials": [dataclasses.asdict(t) for t in trials]})

        result = most_stable_within_budget(request, args.budget, gains, args.evaluations, on_trial=on_trial,
                                           start=start, merit=args.merit)
    except ValueError as exc:
        fail(str(exc))
    except RuntimeError as exc:
        print(f"failed: {exc}", file=sys.stderr)
        return FAILED
    write_gait(args.out / "gait.h5", result.best, result.best.request.build_model())
    summary = {**header, "optimum_cost": result.optimum.solution.cost,
               "optimum_max_multiplier": result.trials[0].max_multiplier,
               "optimum_max_multiplier_differences": max_multiplier(result.optimum, "differences"),
               "best_cost": result.best.solution.cost,
               "best_max_multiplier": min((t.merit for t in result.trials), default=math.inf),
               "best_max_multiplier_differences": max_multiplier(result.best, "differences"),
               "budget": result.budget, "trials": [dataclasses.asdict(t) for t in result.trials]}
    _write_json(args.out / "search.json", summary)
    print(f"optimum: cost {summary['optimum_cost']:.5g}, max |multiplier| {summary['optimum_max_multiplier']:.4g}; "
          f"most stable within budget {result.budget:g}: cost {summary['best_cost']:.5g}, "
          f"max |multiplier| {summary['best_max_multiplier']:.4g} ({len(result.trials)} gaits); wrote {args.out / 'gait.h5'}")
    return 0 if result.best.status == "solved" else FAILED


if __name__ == "__main__":
    sys.exit(main())
