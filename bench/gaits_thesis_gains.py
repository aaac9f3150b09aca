"""The thesis's own Kneed Walker model at +4.3 deg uphill (issue 16 items 2 and 5): every
joint torque a damped spring with NO sign constraint on its gains (thesis 4.1, (4.1)-(4.3):
"parameterised as damped springs"; neither (4.9)-(4.10) nor SPEC section 3 bounds their
sign), a LABELLED variant of the walker's bounds (``KNEED.control_bounds``: kK1, dK1, kK2,
dK2, kH, kTo, dTo >= 0), never the committed table's.

Bent-contact (heel strike on a bent knee that locks in early stance, the Fig. 4.2 uphill
family), Radau-5 on 54 intervals, warm solves (``WARM_OPTIONS``, at most 300 IPOPT
iterations, ``--cap`` s each) from the stored relaxed bent-contact optimum at the point
(``results/bench/gaits_uphill_energy.npz``, bounds of ``bench.gaits_uphill.RELAXED``),
else from this run's signed-gain optimum at the previous point (iterate and
multipliers). Variants: ``thesis-gains``, bent-contact with the signed gains; ``touch/B``,
the same phases with the swing knee's graze of that optimum (or of its start, if it did
not converge) made a touch of its limit (``problems.gaits.swing_lock.touch_split``: a
phase boundary with the knee strike (4.6) the exact flow takes there, the knee free after
it, ``bench.gaits_exact``), under the bounds B of ``TOUCH_BOUNDS``.

Per point and variant: IPOPT status, cost, the judge's verdict (re-simulation within 1e-4
of the transcription's own first state, targets), knee bend at contact and lean (deg),
the gains, max |Floquet multiplier|, the largest multipliers per constraint kind, and
``bench.gaits_exact_diagnose.diagnose`` (exact-flow events, least limit distance and clearance at
and between the points).

``python -m bench.gaits_thesis_gains [--cap S] [--point KMH,M,DEG ...]`` writes
``results/bench/gaits_thesis_gains.json`` after every solve (rows of other runs kept, a
point's variant replaced by its rerun).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

from bench.gaits_exact import write_rows
from bench.gaits_exact_diagnose import summary
from bench.gaits_uphill import RELAXED
from bench.gaits_uphill_energy import load_store, parse_point
from bench.gaits_uphill_energy_report import point_key
import numpy as np

from ocp.hybrid import build_step_nlp, step_layout
from ocp.nlp_derivatives import exact_derivatives
from ocp.solve import SolverOptions
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.strategy import WARM_OPTIONS, CappedSolver, nlp_parameters
from problems.gaits.swing_lock import resequenced, touch_problem, touch_split

THESIS_GAINS = {"kK1": (-100.0, 100.0), "dK1": (-10.0, 10.0), "kK2": (-100.0, 100.0), "dK2": (-10.0, 10.0),
                "kH": (-100.0, 100.0), "kTo": (-200.0, 200.0), "dTo": (-50.0, 50.0)}
"""Spring and damper gains of either sign (magnitudes as the walker's upper bounds); rest
angles and the impulse keep the walker's bounds."""
TOUCH_BOUNDS = {"thesis-gains": THESIS_GAINS, "relaxed": RELAXED, "committed": {}}
"""Bound sets of the touch variant: the signed gains; ``bench.gaits_uphill.RELAXED`` (kK1,
dK1, dTo of either sign); the walker's own (gains >= 0; the start's controls clipped)."""
POINTS = ((5.0, 0.7, 4.3), (5.0, 0.8, 4.3), (5.0, 0.6, 4.3), (4.5, 0.7, 4.3))
SEQUENCE = "bent-contact"
STORE = Path("results/bench/gaits_uphill_energy.npz")


def _request(point) -> GaitRequest:
    return GaitRequest(model="kneed", speed_kmh=point[0], step_length=point[1], slope_deg=point[2],
                       knee_sequence=SEQUENCE, method="radau5", nodes=54)


def _solver(problem, options):
    kinds: list[str] = []
    nlp = build_step_nlp(problem, kinds)
    return CappedSolver(nlp, exact_derivatives(nlp), options), kinds


def _clipped(guess: dict, problem, model) -> dict:
    """``guess`` with its controls clipped to ``problem``'s bounds."""
    bounds = np.array([problem.control_bounds[c] for c in model.control_names], float)
    return {**guess, "P": np.clip(np.asarray(guess["P"], float).reshape(1, -1), bounds[:, 0], bounds[:, 1])}


def run(points, cap: float, save, bounds_sets=tuple(TOUCH_BOUNDS), bent_contact: bool = True) -> list[dict]:
    """Per point: bent-contact with the signed gains, then the touch variant (the swing-knee
    graze of the bent-contact optimum made a touch, ``problems.gaits.swing_lock``) under
    each bound set of ``bounds_sets``, all from the same start (without ``bent_contact``
    the touch variants start from the stored start itself)."""
    store = load_store(STORE)
    options = SolverOptions(max_iter=300, extra=dict(WARM_OPTIONS))
    rows: list[dict] = []
    first = _request(points[0])
    model = first.build_model()
    base = dataclasses.replace(step_problem(first, model, first.intervals), slope_parameter=True,
                               control_bounds={**first.walker.control_bounds, **THESIS_GAINS})
    t0 = time.perf_counter()
    solver, kinds = _solver(base, options) if bent_contact else (None, [])
    build_s = round(time.perf_counter() - t0, 2)
    previous = None
    for point in points:
        request = _request(point)
        stored = store.get(point_key(point))
        if stored is not None:
            w, duals, start = stored["w"], None, "stored relaxed bent-contact optimum at the point"
        elif previous is not None:
            w, duals, start = previous[1], previous[2], f"this run's thesis-gains optimum at {previous[0]}"
        else:
            rows.append(dict(point=list(point), skipped="no start"))
            continue
        solution = None
        if solver is not None:
            row = dict(point=list(point), variant="thesis-gains", sequence=SEQUENCE, start=start, build_s=build_s)
            t0 = time.perf_counter()
            solution = solver.solve(w, nlp_parameters(request), cap, duals)
            row.update(summary(request, model, base, solution, time.perf_counter() - t0, kinds))
            rows.append(row)
            _log(row)
            save(rows)
        converged = solution is not None and solution.success
        values = solution.values if converged else base_values(base, w)
        if converged:
            previous = (list(point), solution.w, (solution.lam_g, solution.lam_x))
        modes, fractions = touch_split(base, values)
        for name in bounds_sets:
            bounds = TOUCH_BOUNDS[name]
            row = dict(point=list(point), variant=f"touch/{name}", start="the thesis-gains bent-contact "
                       + ("optimum" if converged else "start") + ", its swing-knee graze made a touch",
                       phases=[[list(m) for m in mode] for mode in modes], fractions=[round(f, 5) for f in fractions])
            target = touch_problem(request, request.intervals, modes, fractions, bounds)
            t0 = time.perf_counter()
            touch_solver, touch_kinds = _solver(target, options)
            row["build_s"] = round(time.perf_counter() - t0, 2)
            guess = touch_solver.nlp.layout.pack(_clipped(resequenced(base, values, target, fractions), target, model))
            t0 = time.perf_counter()
            touched = touch_solver.solve(guess, nlp_parameters(request), cap)
            row.update(summary(request, model, target, touched, time.perf_counter() - t0, touch_kinds))
            rows.append(row)
            _log(row)
            save(rows)
    return rows


def base_values(problem, w) -> dict:
    """The unpacked iterate ``w`` of ``problem`` (states, accelerations, torques, durations, controls)."""
    return dict(step_layout(problem).unpack(w))


def _log(row: dict) -> None:
    print(json.dumps({k: v for k, v in row.items() if k != "diagnosis"}, default=float), file=sys.stderr, flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_thesis_gains", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--point", action="append", type=parse_point,
                   help="KMH,M,DEG (repeatable, in order; default: the module's POINTS)")
    p.add_argument("--bounds", action="append", choices=sorted(TOUCH_BOUNDS),
                   help="bound set(s) of the touch variant (default: all)")
    p.add_argument("--no-bent-contact", action="store_true",
                   help="skip the signed-gain bent-contact solve: the touch variants start from the stored start")
    p.add_argument("--cap", type=float, default=40.0, help="wall-time cap of each IPOPT solve, s (default 40)")
    p.add_argument("--out", type=Path, default=Path("results/bench/gaits_thesis_gains.json"), help="output JSON")
    args = p.parse_args(argv)
    if not args.cap > 0:
        print("error: --cap must be > 0", file=sys.stderr)
        return 2
    command = "python -m bench.gaits_thesis_gains " + " ".join(argv if argv is not None else sys.argv[1:])

    def save(rows):
        write_rows(args.out, command, rows)

    run(args.point or POINTS, args.cap, save, tuple(args.bounds or TOUCH_BOUNDS), not args.no_bent_contact)
    return 0


if __name__ == "__main__":
    sys.exit(main())
