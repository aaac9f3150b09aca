"""Benchmark: the smoother (issue 12 item 6).

``python -m bench.smooth`` measures, in this process, one after the other:

* **whole**: the whole command ``python -m problems.smooth clip.h5 --out out.h5 --rate 120``
  (a child process: imports, reading, kinematic fit, environment, the 30, 60, 120 Hz
  stages, writing) on the first 4 s of the DeepMimic run (30 Hz data; 481 frames x 35
  unknowns in the last stage), its wall time and the stage lines it prints;
* **scaling**: for 2, 4 and 8 s of the DeepMimic walk (extended beyond its 6.3 s by its
  own 1.267 s cycle, 1.239 m per cycle), at 120 Hz: the stage build and the evaluations
  of one IPOPT iteration (energy gradient, Hessian; the least of ``REPEATS``, wall and CPU
  seconds), their ratio per doubling of the length; with ``--whole-scaling`` also the
  whole smoother at ``--scaling-rate`` Hz (one stage at the data rate by default);
* **solvers**: the 30 Hz stage of the first ``--solver-seconds`` s of the walk from the
  same start (the kinematic fit and the initial environment) by IPOPT (the package) and
  by scipy's L-BFGS-B with the same
  energy and its exact gradient (the thesis's optimiser); the time of each to reach the
  lower of the two final energies within 1e-4 relative (L-BFGS-B stops at
  ``--lbfgs-factor`` times IPOPT's time if it has not reached it: the ratio is then a
  lower bound);
* **profile**: where a 120 Hz stage's time goes (4 s of the run; :func:`profile`).

Every part runs with OpenBLAS's threads as the smoother sets them (``SmoothOptions.blas_threads``,
:mod:`problems.smooth.blas`: the command's child process in ``smooth_motion``, the others here).
Writes ``results/bench/smooth.json`` (every number, the machine, the load average at the
start and end of every part, the code version, the command) and a summary
``results/bench/smooth.md`` atomically, after every part.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import tempfile
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from bench.smooth_report import REPEATS, markdown
from problems.common.atomic import atomic_path
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion, write_motion
from problems.smooth.blas import blas_threads
from problems.smooth.energy import sequence_energy
from problems.smooth.resample import observations_at, resample_poses, stage_times
from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions, initial_environment, smooth_motion
from problems.smooth.stage import THREADS, Stage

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


def command(motion: Motion, rate: float, timeout: float, threads: int = THREADS) -> dict:
    """The whole CLI on ``motion`` (written to a temporary file) to ``rate`` Hz, in a child
    process: wall time, its CPU time (user + system, all its threads: under the load of a
    shared machine the wall time is the CPU time over the share it got), exit code (None:
    stopped after ``timeout`` s) and the lines it printed."""
    with tempfile.TemporaryDirectory() as tmp:
        source, out = Path(tmp) / "clip.h5", Path(tmp) / "out.h5"
        write_motion(source, motion)
        argv = [sys.executable, "-m", "problems.smooth", str(source), "--out", str(out), "--rate", f"{rate:g}",
                "--threads", str(threads)]
        start, before = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
        with subprocess.Popen(argv, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                              cwd=Path(__file__).resolve().parents[1]) as child:
            try:
                _, err = child.communicate(timeout=timeout)
            except subprocess.TimeoutExpired:
                child.terminate()
                _, err = child.communicate()
            code = None if child.returncode < 0 else child.returncode
        wall, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    lines = [line for line in err.splitlines() if line.strip()]
    for line in lines:
        print("   ", line, file=sys.stderr, flush=True)
    return {"command": f"python -m problems.smooth clip.h5 --out out.h5 --rate {rate:g} --threads {threads}",
            "seconds": wall, "cpu_seconds": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime),
            "exit_code": code, "timeout_s": timeout, "output": lines}


def _forget(stage: Stage) -> None:
    """Drop what the stage keeps of its last evaluations (the per-window blocks, the gradient,
    the Hessian, the exact second-order blocks: :mod:`problems.smooth.blocks`,
    :mod:`problems.smooth.newton`), so a call is timed fresh (at 4fdcb95 the blocks were kept:
    that profile's Gauss-Newton and exact Hessians are the assembly from kept blocks)."""
    stage._gradient._key = stage._last_h = stage._inner = stage._blocks._key = None


def _timed(fn, *args, stage: Stage | None = None) -> tuple[float, float]:
    """(wall, CPU) seconds of ``fn(*args)``, the least of ``REPEATS`` calls (each fresh:
    ``stage``'s kept evaluations dropped before it)."""
    walls, cpus = [], []
    for _ in range(REPEATS):
        if stage is not None:
            _forget(stage)
        w, c = time.perf_counter(), time.process_time()
        fn(*args)
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return min(walls), min(cpus)


def iteration_cost(motion: Motion, rate: float, threads: int = THREADS) -> dict:
    """The stage build and one energy gradient and one Hessian of the stage at ``rate``."""
    fit = fit_motion(motion)
    t = stage_times((motion.n_frames - 1) / motion.fps, rate)
    q = resample_poses(fit.q, motion.t, t, fit.body.quaternion_offsets)
    o = SmoothOptions()
    built, cpu = time.perf_counter(), time.process_time()
    stage = Stage(fit.body, motion.names, motion.up, len(t), rate, o.weights, False, o.contact, o.contact_segments,
                  threads=threads)
    build, build_cpu = time.perf_counter() - built, time.process_time() - cpu
    y, w = observations_at(motion.positions, motion.confidence, motion.fps, t)
    p = stage.parameters(y, w, q)
    x = stage.pack(q, np.array([0, 0, 0.0, 0, 0, 2.0, 0.7, 0.7]))
    gradient = _timed(stage.value_and_gradient, x, p, stage=stage)
    value = _timed(stage.value, x, p)
    hessian = _timed(stage.hessian_nonzeros, x, p, stage=stage)
    # a lagged iteration's gradient (Stage(hessian_lag=2): by reverse mode, without the Jacobian)
    lagged = Stage(fit.body, motion.names, motion.up, len(t), rate, o.weights, False, o.contact, o.contact_segments,
                   threads=threads, hessian_lag=2)
    reverse = _timed(lagged.value_and_gradient, x, p, stage=lagged)
    g, g_reverse = stage.value_and_gradient(x, p)[1], lagged.value_and_gradient(x, p)[1]
    return {"frames": len(t), "threads": stage.threads, "stage_build_s": build, "stage_build_cpu_s": build_cpu,
            "gradient_s": gradient[0], "gradient_cpu_s": gradient[1], "value_s": value[0], "value_cpu_s": value[1],
            "hessian_s": hessian[0], "hessian_cpu_s": hessian[1], "reverse_gradient_s": reverse[0],
            "reverse_gradient_cpu_s": reverse[1],
            "reverse_gradient_max_relative_difference": float(np.abs(g_reverse - g).max() / np.abs(g).max())}


def per_doubling(rows: dict) -> dict:
    """Ratio of each cost between consecutive lengths (2 -> 4 s, 4 -> 8 s)."""
    keys = ("stage_build_s", "stage_build_cpu_s", "gradient_s", "gradient_cpu_s", "hessian_s", "hessian_cpu_s",
            "reverse_gradient_s", "reverse_gradient_cpu_s")
    lengths = sorted(rows, key=float)
    return {f"{a}->{b}": {k: rows[b]["iteration_120hz"][k] / rows[a]["iteration_120hz"][k] for k in keys
                          if k in rows[a]["iteration_120hz"] and k in rows[b]["iteration_120hz"]}
            for a, b in zip(lengths, lengths[1:])}


def solvers(motion: Motion, factor: float, cap_s: float, threads: int = THREADS) -> dict:
    """IPOPT against L-BFGS-B on the data-rate stage from the same start."""
    fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
    o = SmoothOptions()
    t = stage_times((motion.n_frames - 1) / motion.fps, motion.fps)
    stage = Stage(fit.body, motion.names, motion.up, len(t), motion.fps, o.weights, False, o.contact,
                  o.contact_segments, max_iterations=o.max_iterations, tolerance=o.tolerance, threads=threads)
    theta, lower, upper = initial_environment(stage, fit.q, motion.up, o.contact_segments, o.contact)
    y, w = observations_at(motion.positions, motion.confidence, motion.fps, t)
    p = stage.parameters(y, w, fit.q)
    lbx, ubx = stage.bounds(lower, upper)
    x0 = np.clip(stage.pack(fit.q, theta), lbx, ubx)
    sol = stage.solve(fit.q, theta, p, lower, upper)
    ipopt_s = sol.wall_time
    e_ipopt = float(sum(sol.energy.values()))
    trace: list[tuple[float, float]] = []
    start = time.perf_counter()
    budget = min(factor * ipopt_s, cap_s)

    class Budget(Exception):
        pass

    # L-BFGS-B needs no Hessian: its gradient by casadi's reverse mode of the mapped energy
    # (cheaper alone than the stage's, which evaluates the blocks it shares with the Hessian)
    xs, ps = ca.MX.sym("x", stage.n_x), ca.MX.sym("p", stage.n_p)
    energy = sum(sequence_energy(stage.fns, *stage._split(xs, ps)).values())
    gradient = ca.Function("energy_gradient", [xs, ps], [energy, ca.gradient(energy, xs)])

    def fun(x):
        f, g = (np.asarray(v).ravel() for v in gradient(x, p))
        f = float(f[0])
        trace.append((time.perf_counter() - start, f))
        if trace[-1][0] > budget:
            raise Budget
        return f, g

    try:
        res = minimize(fun, x0, jac=True, method="L-BFGS-B", bounds=list(zip(lbx, ubx)),
                       options={"maxiter": 100000, "maxfun": 1000000, "ftol": 1e-12, "gtol": 1e-9, "maxcor": 20})
        lbfgs_status = str(res.message)
    except Budget:
        lbfgs_status = f"stopped at {budget / ipopt_s:.3g} x IPOPT's time"
    e_lbfgs = min(f for _, f in trace)
    target = min(e_ipopt, e_lbfgs) * (1 + 1e-4)
    reached = [s for s, f in trace if f <= target]
    lbfgs_to_target = reached[0] if reached else None
    ipopt_to_target = ipopt_s if e_ipopt <= target else None
    ratio = (lbfgs_to_target / ipopt_to_target) if (lbfgs_to_target and ipopt_to_target) else None
    lower_bound = (trace[-1][0] / ipopt_s) if lbfgs_to_target is None and ipopt_to_target else None
    return {"frames": len(t), "ipopt": {"seconds": ipopt_s, "energy": e_ipopt, "iterations": sol.iterations,
                                         "status": sol.status, "converged": sol.success,
                                         "remaining_decrease": sol.remaining,
                                         "remaining_decrease_note": sol.decrement + " Newton decrement"
                                         + ("" if np.isfinite(sol.remaining) else "; null: infinite (the Hessian "
                                            "not positive definite there)")},
            "lbfgsb": {"seconds": trace[-1][0], "energy": e_lbfgs, "evaluations": len(trace), "status": lbfgs_status},
            "target_energy": target, "ipopt_to_target_s": ipopt_to_target, "lbfgsb_to_target_s": lbfgs_to_target,
            "ratio_lbfgsb_over_ipopt": ratio, "ratio_lower_bound": lower_bound}


def profile(motion: Motion, rate: float, iterations: int, threads: int = THREADS) -> dict:
    """Where a stage's time goes: the stage at ``rate`` from the kinematic fit, ``iterations``
    Gauss-Newton IPOPT iterations with IPOPT's timers per callback; then, at the end point,
    one exact Hessian and one certificate (:meth:`Stage.remaining_decrease`)."""
    fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
    o = SmoothOptions()
    t = stage_times((motion.n_frames - 1) / motion.fps, rate)
    q = resample_poses(fit.q, motion.t, t, fit.body.quaternion_offsets)
    built = time.perf_counter()
    stage = Stage(fit.body, motion.names, motion.up, len(t), rate, o.weights, False, o.contact, o.contact_segments,
                  max_iterations=iterations, tolerance=o.tolerance, threads=threads, polish=None)
    build = time.perf_counter() - built
    theta, lower, upper = initial_environment(stage, q, motion.up, o.contact_segments, o.contact)
    y, w = observations_at(motion.positions, motion.confidence, motion.fps, t)
    p = stage.parameters(y, w, q)
    sol = stage.solve(q, theta, p, lower, upper)
    stats = stage._solver.stats()
    timers = {k: float(v) for k, v in stats.items() if k.startswith(("t_wall_", "t_proc_", "n_call_"))}
    x = stage.pack(sol.q, sol.theta)
    lbx, ubx = stage.bounds(lower, upper)
    gauss_newton = _timed(stage.hessian_nonzeros, x, p, False, stage=stage)
    start, cpu = time.perf_counter(), time.process_time()
    stage._exact_blocks()               # built on a stage's first certificate
    blocks = (time.perf_counter() - start, time.process_time() - cpu)
    _forget(stage)                      # then once each, fresh (481 frames: tens of s)
    start, cpu = time.perf_counter(), time.process_time()
    stage.hessian_nonzeros(x, p, True)
    exact = (time.perf_counter() - start, time.process_time() - cpu)
    _forget(stage)
    start, cpu = time.perf_counter(), time.process_time()
    certificate = stage.remaining_decrease(x, p, lbx, ubx)
    return {"frames": len(t), "rate_hz": rate, "stage_build_s": build, "iterations": sol.iterations,
            "status": sol.status, "solve_s": sol.wall_time, "ipopt_timers": timers,
            "exact_blocks_build_s": blocks[0], "exact_blocks_build_cpu_s": blocks[1],
            "hessian_exact_s": exact[0], "hessian_exact_cpu_s": exact[1],
            "hessian_gauss_newton_s": gauss_newton[0], "hessian_gauss_newton_cpu_s": gauss_newton[1],
            "certificate_s": time.perf_counter() - start, "certificate_cpu_s": time.process_time() - cpu,
            "certificate": certificate,
            "certificate_note": "the exact Newton decrement (energy units); null: infinite, the exact Hessian not "
                                "positive definite there" if not np.isfinite(certificate) else "the exact Newton decrement"}


PARTS = ("whole", "scaling", "solvers", "profile")


def finite(value):
    """``value`` with every non-finite float replaced by None (strict JSON; the reasons are
    beside them: e.g. ``certificate_note``)."""
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    if isinstance(value, (float, np.floating)) and not np.isfinite(value):
        return None
    return value


def _code_version() -> str:
    """The commit the numbers were measured at (``+changes`` if problems/smooth differs)."""
    root = Path(__file__).resolve().parents[1]
    run = lambda *a: subprocess.run(["git", *a], capture_output=True, text=True, cwd=root).stdout.strip()  # noqa: E731
    dirty = run("status", "--porcelain", "--", "problems/smooth", "bench/smooth.py")
    return run("rev-parse", "--short", "HEAD") + ("+changes" if dirty else "")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.smooth", description=__doc__.splitlines()[0])
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=list(PARTS),
                        help="which parts to run, in this order (default: all); the others keep the "
                             "numbers already in the output file")
    parser.add_argument("--scaling-rate", type=float, default=30.0,
                        help="output rate (Hz) of the --whole-scaling runs (default %(default)s)")
    parser.add_argument("--lbfgs-factor", type=float, default=10.0,
                        help="stop L-BFGS-B at this multiple of IPOPT's time (default %(default)s)")
    parser.add_argument("--lbfgs-max-seconds", type=float, default=420.0,
                        help="and at most this many seconds (default %(default)s)")
    parser.add_argument("--whole-scaling", action="store_true", help="also time the whole smoother per length")
    parser.add_argument("--whole-timeout", type=float, default=1080.0,
                        help="stop the whole command after this many seconds and record how far it got "
                             "(default %(default)s)")
    parser.add_argument("--solver-seconds", type=float, default=2.0,
                        help="length (s) of the walk for the solver comparison (default %(default)s)")
    parser.add_argument("--profile-iterations", type=int, default=10,
                        help="IPOPT iterations of the profiled 120 Hz stage (default %(default)s)")
    parser.add_argument("--threads", type=int, default=THREADS,
                        help="threads the smoother's Hessian blocks are evaluated on in every part (integer >= 1; "
                             "default %(default)s; 1 when the machine is shared)")
    parser.add_argument("--out", type=Path, default=OUT, help="output JSON (default results/bench/smooth.json)")
    parser.add_argument("--report-only", action="store_true",
                        help="only rewrite the Markdown summary (.md beside --out) from the JSON")
    args = parser.parse_args(argv)
    if args.report_only:
        if not args.out.exists():
            print(f"error: {args.out} does not exist", file=sys.stderr)
            return 2
        with atomic_path(args.out.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(json.loads(args.out.read_text())))
        return 0
    if not (args.lbfgs_factor > 0 and args.solver_seconds > 0 and args.scaling_rate > 0 and args.threads >= 1
            and args.profile_iterations >= 1):
        print("error: --lbfgs-factor, --solver-seconds, --scaling-rate, --threads and --profile-iterations must be "
              "positive", file=sys.stderr)
        return 2
    report = json.loads(args.out.read_text()) if args.out.exists() else {}
    report.update({"command": "python -m bench.smooth " + " ".join(argv if argv is not None else sys.argv[1:]),
                   "machine": {"platform": platform.platform(), "python": platform.python_version(),
                               "cpus": os.cpu_count()},
                   "blas_threads_env": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")}})

    def save() -> None:
        with atomic_path(args.out) as tmp:
            tmp.write_text(json.dumps(finite(report), indent=1, default=float, allow_nan=False) + "\n")
        with atomic_path(args.out.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(report))

    for part in args.parts:
        load = os.getloadavg()
        # the smoother limits OpenBLAS's threads in smooth_motion (the whole command's child does it
        # itself); the parts that time its stages directly run under the same limit
        with blas_threads(None if part == "whole" else SmoothOptions().blas_threads):
            if part == "whole":
                print("whole command: 4 s run to 120 Hz", file=sys.stderr, flush=True)
                row = command(clip("deepmimic_run", 4.0), 120.0, args.whole_timeout, args.threads)
            elif part == "scaling":
                lengths: dict = {}
                row = {"lengths": lengths}
                for seconds in (2.0, 4.0, 8.0):      # saved after each length: a stopped run keeps them
                    print(f"scaling: {seconds:g} s walk", file=sys.stderr, flush=True)
                    motion = clip("deepmimic_walk", seconds)
                    lengths[f"{seconds:g}"] = {"iteration_120hz": iteration_cost(motion, 120.0, args.threads)}
                    if args.whole_scaling:
                        lengths[f"{seconds:g}"]["whole"] = whole(motion, args.scaling_rate)
                    row.update(per_doubling=per_doubling(lengths), code=_code_version(),
                               load_average_start_end=[load, os.getloadavg()])
                    report["scaling"] = row
                    save()
            elif part == "profile":
                print(f"profile: 4 s run, 120 Hz stage, {args.profile_iterations} iterations", file=sys.stderr, flush=True)
                row = profile(clip("deepmimic_run", 4.0), 120.0, args.profile_iterations, args.threads)
            else:
                print(f"solvers ({args.solver_seconds:g} s walk, 30 Hz stage)", file=sys.stderr, flush=True)
                row = solvers(clip("deepmimic_walk", args.solver_seconds), args.lbfgs_factor, args.lbfgs_max_seconds,
                              args.threads)
        row["load_average_start_end"] = [load, os.getloadavg()]
        row["code"] = _code_version()
        row["threads"] = args.threads
        row["blas_threads"] = SmoothOptions().blas_threads
        report[{"whole": "whole_4s_120hz"}.get(part, part)] = row
        save()
    print(json.dumps({k: report[k] for k in report if k != "scaling"}, indent=1, default=float)[:3000], file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
