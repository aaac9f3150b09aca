"""Benchmark: the smoother (issue 12 item 6).

``python -m bench.smooth`` measures, in this process, one after the other:

* **whole**: ``smooth_motion`` of the first 4 s of the DeepMimic run (30 Hz data) to
  120 Hz (481 frames x 35 unknowns in the last stage), timed as the CLI runs it (kinematic
  fit, environment, the 30, 60, 120 Hz stages);
* **scaling**: for 2, 4 and 8 s of the DeepMimic walk (extended beyond its 6.3 s by its
  own 1.267 s cycle, 1.239 m per cycle), the cost of one IPOPT iteration's evaluations
  (energy gradient plus the Hessian) at 120 Hz, and with ``--whole-scaling`` the whole
  smoother at ``--scaling-rate`` Hz (one stage at the data rate by default);
* **solvers**: the 30 Hz stage of the first ``--solver-seconds`` s of the walk from the
  same start (the kinematic fit and the initial environment) by IPOPT (the package) and
  by scipy's L-BFGS-B with the same
  energy and its exact gradient (the thesis's optimiser); the time of each to reach the
  lower of the two final energies within 1e-4 relative (L-BFGS-B stops at
  ``--lbfgs-factor`` times IPOPT's time if it has not reached it: the ratio is then a
  lower bound).

Writes ``results/bench/smooth.json`` (every number, the machine, the command) atomically.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from problems.common.atomic import atomic_path
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth.resample import observations_at, resample_poses, stage_times
from problems.smooth.smoother import SmoothOptions, initial_environment, smooth_motion
from problems.smooth.stage import Stage

DATA = Path(__file__).resolve().parents[1] / "tests" / "data"
OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth.json"
WALK_CYCLE_FRAMES = 38
WALK_CYCLE_SHIFT_M = 1.239


def clip(name: str, seconds: float) -> Motion:
    """The first ``seconds`` of a shared clip (the walk extended by its cycle if needed)."""
    m = read_motion(DATA / f"{name}.h5")
    n = int(round(seconds * m.fps)) + 1
    p = np.array(m.positions)
    while len(p) < n:  # frame k + cycle = frame k shifted by a cycle's advance
        p = np.concatenate([p, p[-WALK_CYCLE_FRAMES:] + np.array([WALK_CYCLE_SHIFT_M, 0.0, 0.0])])
    return Motion(m.fps, m.up, f"first {seconds:g} s of {name}", m.names, p[:n], subject=m.subject)


def whole(motion: Motion, rate: float) -> dict:
    lines: list[str] = []
    start = time.perf_counter()
    result = smooth_motion(motion, SmoothOptions(rate_hz=rate), progress=lines.append)
    wall = time.perf_counter() - start
    for line in lines:
        print("   ", line, file=sys.stderr, flush=True)
    return {"seconds": wall, "status": result.status, "reason": result.reason, "frames_out": len(result.t),
            "iterations": result.iterations, "stages": [s.__dict__ for s in result.stages], "progress": lines}


def iteration_cost(motion: Motion, rate: float) -> dict:
    """One energy gradient and one Hessian of the stage at ``rate`` (s)."""
    fit = fit_motion(motion)
    t = stage_times((motion.n_frames - 1) / motion.fps, rate)
    q = resample_poses(fit.q, motion.t, t, fit.body.quaternion_offsets)
    o = SmoothOptions()
    built = time.perf_counter()
    stage = Stage(fit.body, motion.names, motion.up, len(t), rate, o.weights, False, o.contact, o.contact_segments)
    build = time.perf_counter() - built
    y, w = observations_at(motion.positions, motion.confidence, motion.fps, t)
    p = stage.parameters(y, w, q)
    x = stage.pack(q, np.array([0, 0, 0.0, 0, 0, 2.0, 0.7, 0.7]))
    t0 = time.perf_counter()
    stage.value_and_gradient(x, p)
    t1 = time.perf_counter()
    stage.hessian_nonzeros(x, p)
    t2 = time.perf_counter()
    return {"frames": len(t), "stage_build_s": build, "gradient_s": t1 - t0, "hessian_s": t2 - t1}


def solvers(motion: Motion, factor: float) -> dict:
    """IPOPT against L-BFGS-B on the data-rate stage from the same start."""
    fit = fit_motion(motion)
    o = SmoothOptions()
    t = stage_times((motion.n_frames - 1) / motion.fps, motion.fps)
    stage = Stage(fit.body, motion.names, motion.up, len(t), motion.fps, o.weights, False, o.contact,
                  o.contact_segments, max_iterations=500)
    theta, lower, upper = initial_environment(stage, fit.q, motion.up, o.contact_segments)
    y, w = observations_at(motion.positions, motion.confidence, motion.fps, t)
    p = stage.parameters(y, w, fit.q)
    lbx, ubx = stage.bounds(lower, upper)
    x0 = np.clip(stage.pack(fit.q, theta), lbx, ubx)
    start = time.perf_counter()
    sol = stage.solve(fit.q, theta, p, lower, upper)
    ipopt_s = time.perf_counter() - start
    e_ipopt = float(sum(sol.energy.values()))
    trace: list[tuple[float, float]] = []
    start = time.perf_counter()
    budget = factor * ipopt_s

    class Budget(Exception):
        pass

    def fun(x):
        f, g = stage.value_and_gradient(x, p)
        trace.append((time.perf_counter() - start, f))
        if trace[-1][0] > budget:
            raise Budget
        return f, g

    try:
        res = minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lbx, ubx)),
                       options={"maxiter": 100000, "maxfun": 1000000, "ftol": 1e-12, "gtol": 1e-9, "maxcor": 20})
        lbfgs_status = str(res.message)
    except Budget:
        lbfgs_status = f"stopped at {factor:g} x IPOPT's time"
    e_lbfgs = min(f for _, f in trace)
    target = min(e_ipopt, e_lbfgs) * (1 + 1e-4)
    reached = [s for s, f in trace if f <= target]
    lbfgs_to_target = reached[0] if reached else None
    ipopt_to_target = ipopt_s if e_ipopt <= target else None
    ratio = (lbfgs_to_target / ipopt_to_target) if (lbfgs_to_target and ipopt_to_target) else None
    lower_bound = (trace[-1][0] / ipopt_s) if lbfgs_to_target is None and ipopt_to_target else None
    return {"frames": len(t), "ipopt": {"seconds": ipopt_s, "energy": e_ipopt, "iterations": sol.iterations,
                                         "status": sol.status},
            "lbfgsb": {"seconds": trace[-1][0], "energy": e_lbfgs, "evaluations": len(trace), "status": lbfgs_status},
            "target_energy": target, "ipopt_to_target_s": ipopt_to_target, "lbfgsb_to_target_s": lbfgs_to_target,
            "ratio_lbfgsb_over_ipopt": ratio, "ratio_lower_bound": lower_bound}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.smooth", description=__doc__.splitlines()[0])
    parser.add_argument("--scaling-rate", type=float, default=30.0, help="output rate (Hz) of the scaling runs")
    parser.add_argument("--lbfgs-factor", type=float, default=10.0,
                        help="stop L-BFGS-B at this multiple of IPOPT's time (default %(default)s)")
    parser.add_argument("--skip-whole", action="store_true", help="skip the 4 s clip at 120 Hz")
    parser.add_argument("--whole-scaling", action="store_true", help="also time the whole smoother per length")
    parser.add_argument("--solver-seconds", type=float, default=2.0,
                        help="length (s) of the walk for the solver comparison (default %(default)s)")
    args = parser.parse_args(argv)
    report = {"command": "python -m bench.smooth " + " ".join(argv if argv is not None else sys.argv[1:]),
              "machine": {"platform": platform.platform(), "python": platform.python_version(),
                          "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg()}}

    def save() -> None:
        with atomic_path(OUT) as tmp:
            tmp.write_text(json.dumps(report, indent=1, default=float) + "\n")

    print(f"solvers ({args.solver_seconds:g} s walk, 30 Hz stage)", file=sys.stderr, flush=True)
    report["solvers"] = solvers(clip("deepmimic_walk", args.solver_seconds), args.lbfgs_factor)
    save()
    report["scaling"] = {}
    for seconds in (2.0, 4.0, 8.0):
        print(f"scaling: {seconds:g} s walk", file=sys.stderr, flush=True)
        motion = clip("deepmimic_walk", seconds)
        row = {"iteration_120hz": iteration_cost(motion, 120.0)}
        if args.whole_scaling:
            row["whole"] = whole(motion, args.scaling_rate)
        report["scaling"][f"{seconds:g}"] = row
        save()
    if not args.skip_whole:
        print("whole: 4 s run to 120 Hz", file=sys.stderr, flush=True)
        report["whole_4s_120hz"] = whole(clip("deepmimic_run", 4.0), 120.0)
        save()
    print(json.dumps({k: report[k] for k in report if k != "scaling"}, indent=1, default=float)[:2000], file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
