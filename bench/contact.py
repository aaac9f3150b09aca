"""Benchmark: contact estimation (5.10) by IPOPT with exact derivatives vs L-BFGS-B.

``python -m bench.contact`` fits the body to the 6 s DeepMimic walk once (not timed), builds
the per-frame contact data, then minimises the same objective from the same start with
both solvers, in this process, alternating, ``--repeats`` times each (the frames
``problems.contact`` uses: pose jumps left out). Reported per solve: the wall time to
reach the common final objective within 1e-6 relative (the first iterate with
J <= J* (1 + 1e-6), J* the lowest final objective of all solves; every iterate of both
solvers is feasible, so this is a fair finish line), the wall time to the solver's own
convergence, iterations, final objective and the estimated environment. Each solver's
setup (building its derivative graphs) is inside its timed section. The ratio is that of
the median times to the common objective; the report also splits each time into the setup
and the iterations after it (``median_setup_s``, ``median_iterating_to_common_objective_s``,
``median_iterations_to_common_objective``), and ``evaluation_costs`` times, side by side,
one evaluation of what each solver evaluates per iterate (the objective with its gradient;
the exact Hessian) and the build of the Hessian's graph: the cost per iterate against the
number of iterates is what decides which solver finishes first.

Robustness (``--starts N``): both solvers again from N random starts (tilts within
+-0.1 rad, the other parameters uniform over the middle 90 % of their bounds; the same
starts for both): how many reach the common objective, and their median time to it.
Writes ``results/bench/contact.json`` atomically.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import casadi
import numpy as np
import scipy

from problems.common.atomic import atomic_path
from problems.contact.estimation import SMOOTHING_HZ, smoothness_for
from problems.contact.fit import estimate, initial_theta, theta_bounds
from problems.contact.objective import objective_value
from problems.contact.kinematics import contact_data, kinematics
from problems.mocap.glitches import pose_jump_frames
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion_file import read_motion

DEFAULT_MOTION = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "deepmimic_walk.h5"
SAME_OBJECTIVE_RTOL = 1e-6


def time_to(trace: list[list[float]], target: float) -> float:
    """Seconds until the first iterate of ``trace`` ((seconds, objective) rows) with an
    objective <= ``target``; infinity if none."""
    return next((t for t, f in trace if f <= target), float("inf"))


def iterations_to(trace: list[list[float]], target: float, solver: str) -> int | None:
    """How many iterations ``solver`` took to the first iterate of ``trace`` with an
    objective <= ``target``; None if none. IPOPT's trace starts with iteration 0 (the
    start), L-BFGS-B's with the end of its first iteration."""
    first = 0 if solver == "ipopt" else 1
    return next((k for k, (_, f) in enumerate(trace, start=first) if f <= target), None)


def _median_of_reached(counts) -> float | None:
    """The median of the iteration counts that are not None (runs that reached the
    objective); None if no run did."""
    reached = [c for c in counts if c is not None]
    return statistics.median(reached) if reached else None


def evaluation_costs(data, repeats: int = 200) -> dict:
    """Milliseconds per evaluation, at the common start, of what each solver evaluates:
    the objective, the objective with its gradient (L-BFGS-B's one call per iterate) and
    the exact Hessian as IPOPT gets it; and the milliseconds to build that Hessian's
    graph. Timed side by side, each the mean of ``repeats`` calls after one warm-up."""
    value = objective_value(data)
    theta0 = initial_theta(data, value)
    gradient = value.factory("gradient", ["theta"], ["objective", "grad:objective:theta"])
    built = time.perf_counter()
    theta = casadi.MX.sym("theta", value.size1_in(0))
    hessian = casadi.Function("hessian", [theta], [casadi.triu(casadi.hessian(value(theta), theta)[0])])
    build_ms = (time.perf_counter() - built) * 1e3

    def per_call(function) -> float:
        function(theta0)
        start = time.perf_counter()
        for _ in range(repeats):
            function(theta0)
        return (time.perf_counter() - start) / repeats * 1e3

    return dict(objective_ms=per_call(value), objective_and_gradient_ms=per_call(gradient),
                hessian_ms=per_call(hessian), hessian_build_ms=build_ms)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m bench.contact", description=__doc__.split("\n\n")[0])
    p.add_argument("--motion", type=Path, default=DEFAULT_MOTION, help=f"motion file (default {DEFAULT_MOTION})")
    p.add_argument("--repeats", type=int, default=3, help="solves per solver (default 3)")
    p.add_argument("--starts", type=int, default=8, help="random starts per solver for robustness (default 8)")
    p.add_argument("--out", type=Path, default=Path("results/bench"), help="output directory")
    return p


def random_starts(lower: np.ndarray, upper: np.ndarray, n: int, seed: int = 0) -> np.ndarray:
    """(n, 6) starting thetas: tilts uniform in +-0.1 rad, the rest uniform over the
    middle 90 % of their bounds."""
    rng = np.random.default_rng(seed)
    starts = lower + (upper - lower) * rng.uniform(0.05, 0.95, size=(n, len(lower)))
    starts[:, :2] = rng.uniform(-0.1, 0.1, size=(n, 2))
    return starts


def robustness(data, starts: np.ndarray, target: float) -> dict:
    """Per solver: the runs from ``starts`` and how many reach ``target``."""
    out = {}
    for solver in ("ipopt", "lbfgsb"):
        runs = []
        for guess in starts:
            est = estimate(data, solver, guess=guess)
            runs.append(dict(start=guess.tolist(), objective=est.objective, iterations=est.iterations,
                             wall_s=est.wall_time, to_common_objective_s=time_to(est.trace.tolist(), target)))
        reached = [r["to_common_objective_s"] for r in runs if math.isfinite(r["to_common_objective_s"])]
        out[solver] = dict(runs=runs, reached=len(reached), of=len(runs),
                           median_to_common_objective_s=statistics.median(reached) if reached else None)
        print(f"  from {len(runs)} random starts, {solver} reaches the common objective {len(reached)} times",
              file=sys.stderr)
    return out


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    motion = read_motion(args.motion)
    start = time.perf_counter()
    fit = fit_motion(motion, smoothness=smoothness_for(SMOOTHING_HZ))  # as problems.contact fits it
    kin = kinematics(fit.body, fit.q, motion.fps)
    # the frames the CLI estimates from: pose jumps (the seams of the looped clip) left out
    data = contact_data(fit.body, kin, motion.up).frames(~pose_jump_frames(motion.positions, motion.fps)[kin.frames])
    prepare = time.perf_counter() - start
    print(f"{args.motion.name}: {data.n_frames} frames, {data.n_points} contact points near the ground "
          f"(fit and data {prepare:.1f} s)", file=sys.stderr)
    runs = {"ipopt": [], "lbfgsb": []}
    for _ in range(args.repeats):
        for solver in runs:
            est = estimate(data, solver)
            runs[solver].append(dict(wall_s=est.wall_time, iterations=est.iterations, objective=est.objective,
                                     success=est.success, status=est.status, theta=est.theta.tolist(),
                                     setup_s=est.setup_time, trace=est.trace.tolist()))
            print(f"  {solver}: {est.status}, {est.iterations} it, {est.wall_time:.2f} s, objective {est.objective:.10g}",
                  file=sys.stderr)
    best = min(r["objective"] for rs in runs.values() for r in rs)
    for solver, rs in runs.items():
        for r in rs:
            r["to_common_objective_s"] = time_to(r["trace"], best * (1 + SAME_OBJECTIVE_RTOL))
            r["iterations_to_common_objective"] = iterations_to(r["trace"], best * (1 + SAME_OBJECTIVE_RTOL), solver)
    medians = {s: statistics.median(r["to_common_objective_s"] for r in rs) for s, rs in runs.items()}
    converged = {s: statistics.median(r["wall_s"] for r in rs) for s, rs in runs.items()}
    setup = {s: statistics.median(r["setup_s"] for r in rs) for s, rs in runs.items()}
    iterating = {s: statistics.median(r["to_common_objective_s"] - r["setup_s"] for r in rs) for s, rs in runs.items()}
    f_ipopt, f_lbfgsb = runs["ipopt"][0]["objective"], runs["lbfgsb"][0]["objective"]
    difference = abs(f_ipopt - f_lbfgsb) / abs(f_ipopt)
    report = dict(
        command="python -m bench.contact " + " ".join(sys.argv[1:] if argv is None else argv),
        machine=dict(nproc=os.cpu_count(), platform=platform.platform(), python=sys.version.split()[0],
                     casadi=casadi.__version__, numpy=np.__version__, scipy=scipy.__version__,
                     loadavg=os.getloadavg()),
        motion=str(args.motion), frames=data.n_frames, contact_points=data.n_points, prepare_s=prepare,
        common_objective=best, common_objective_rtol=SAME_OBJECTIVE_RTOL,
        runs=runs, median_to_common_objective_s=medians, median_to_convergence_s=converged,
        median_setup_s=setup, median_iterating_to_common_objective_s=iterating,
        median_iterations_to_common_objective={s: _median_of_reached(r["iterations_to_common_objective"] for r in rs)
                                                for s, rs in runs.items()},
        final_objective_relative_difference=difference, same_objective=difference <= SAME_OBJECTIVE_RTOL,
        speed_ratio_lbfgsb_over_ipopt=medians["lbfgsb"] / medians["ipopt"],
        speed_ratio_to_convergence=converged["lbfgsb"] / converged["ipopt"],
        evaluation_costs=evaluation_costs(data),
    )
    lower, upper = theta_bounds(data)
    report["random_starts"] = robustness(data, random_starts(lower, upper, args.starts), best * (1 + SAME_OBJECTIVE_RTOL))
    args.out.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out / "contact.json") as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    print(f"median time to the common objective: IPOPT {medians['ipopt']:.3f} s, L-BFGS-B {medians['lbfgsb']:.3f} s, "
          f"ratio {report['speed_ratio_lbfgsb_over_ipopt']:.2f} (to convergence: {converged['ipopt']:.3f} s, "
          f"{converged['lbfgsb']:.3f} s); final objectives differ by {difference:.2g} (relative)")
    print(f"  of which setup (derivative graphs): IPOPT {setup['ipopt']:.3f} s, L-BFGS-B {setup['lbfgsb']:.3f} s; "
          f"iterating: IPOPT {iterating['ipopt']:.3f} s, L-BFGS-B {iterating['lbfgsb']:.3f} s")
    costs = report["evaluation_costs"]
    print(f"  per evaluation: objective {costs['objective_ms']:.2f} ms, with gradient "
          f"{costs['objective_and_gradient_ms']:.2f} ms, exact Hessian {costs['hessian_ms']:.2f} ms "
          f"(its graph built in {costs['hessian_build_ms']:.0f} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
