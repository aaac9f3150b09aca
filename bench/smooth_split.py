"""Benchmark: the contact split (``SmoothOptions.contact_split``, :mod:`problems.smooth.split_blocks`)
against the default blocks, side by side in one process (issue 12 item 6).

``python -m bench.smooth_split [--seconds S] [--rate HZ] [--solve-seconds S2] [--solve-rate HZ2]``:

* **blocks**: for the stage at ``--rate`` of the first S s of the DeepMimic run (the default
  options, its kinematic fit at the stage's frames, the initial environment's theta), the
  inverse-dynamics Jacobian of every window (``Stage._dyn_j``; the split's kept blocks forgotten
  before each call) and the exact second-order blocks (``Stage._dyn_h``, with multipliers mu = Q y
  there; after the Jacobian at the same point, as a stage's Hessian is) by both: SX instructions, CPU s (the least
  of ``REPEATS``), their ratio and the largest difference relative to the largest entry;
* **solve**: ``smooth_motion`` on the first S2 s of the run at ``--solve-rate`` (staged from the
  data rate, ``--polish none``, at most each of ``--solve-iterations`` IPOPT iterations per
  solve), with and without the split: wall and CPU s, iterations and energy per stage, the
  final energies' relative difference and the joints' largest distance.

One thread (``--threads 1``, OpenBLAS limited as the smoother does). Writes
``results/bench/smooth_split.md`` atomically.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from bench.smooth import _code_version, clip
from problems.common.atomic import atomic_path
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth.blas import blas_threads
from problems.smooth.blocks import multipliers
from problems.smooth.hessian import window_functions
from problems.smooth.resample import observations_at, resample_poses, stage_times
from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions, initial_environment, smooth_motion
from problems.smooth.stage import Stage

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth_split.md"
REPEATS = 3


def _least_cpu(fn, *args, before=None) -> tuple[float, list[np.ndarray]]:
    """The least CPU s of ``REPEATS`` calls (``before()`` ahead of each, untimed) and the last results."""
    best, out = float("inf"), None
    for _ in range(REPEATS):
        if before is not None:
            before()
        start = time.process_time()
        out = fn(*args)
        best = min(best, time.process_time() - start)
    return best, [np.array(o) for o in out]


def _instructions(stage: Stage) -> tuple[int, int]:
    """SX instructions per window of the inverse-dynamics Jacobian: default (``jacobian_z``) and split
    (``split_w`` + ``split_forces`` + ``split_residual``)."""
    n_q, n_v, J = stage.body.n_q, stage.body.n_v, len(stage.names)
    fused = window_functions(stage.fns, n_q, n_v, J, exact=False)["jacobian_z"].n_instructions()
    split = window_functions(stage.fns, n_q, n_v, J, exact=False, split=True)
    return fused, sum(split[k].n_instructions() for k in ("split_w", "split_forces", "split_residual"))


def blocks(seconds: float, rate: float) -> list[str]:
    motion = clip("deepmimic_run", seconds)
    fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
    o = SmoothOptions()
    t = stage_times((motion.n_frames - 1) / motion.fps, rate)
    q = resample_poses(fit.q, motion.t, t, fit.body.quaternion_offsets)
    weights = np.where(motion.present, motion.confidence, 0.0)
    rows, results = [], {}
    for split in (False, True):
        start = time.process_time()
        stage = Stage(fit.body, motion.names, motion.up, len(t), rate, o.weights, False, o.contact,
                      o.contact_segments, threads=1, certify=True, split=split)
        built = time.process_time() - start
        if not results:
            y, w = observations_at(motion.positions, weights, motion.fps, t)
            p = stage.parameters(y, w, q)
            theta = initial_environment(stage, q, motion.up, o.contact_segments, o.contact)[0]
            X = np.ascontiguousarray(q)
            windows = (X[:-2], X[1:-1], X[2:], theta)
        # the split keeps its last point's blocks (for the second-order blocks there): forgotten before each call
        forget = (lambda: setattr(stage._dyn_j.residual, "_key", None)) if split else None  # noqa: E731
        jac_cpu, (y_w, JT) = _least_cpu(stage._dyn_j, *windows, before=forget)
        n_tau = stage.fns.dynamics.size1_out(1)
        if not results:
            mu = multipliers(np.array(y_w[:, 0]), n_tau, stage._root_curvature)
        start = time.process_time()
        stage._exact_blocks()
        exact_built = time.process_time() - start
        second_cpu, (H,) = _least_cpu(stage._dyn_h, *windows, mu)
        results[split] = (jac_cpu, second_cpu, JT, H)
        rows.append((split, built, exact_built, jac_cpu, second_cpu))
    (j0, s0, J0, H0), (j1, s1, J1, H1) = results[False], results[True]
    n, counts = len(t) - 2, _instructions(stage)
    lines = [f"## Blocks: {n} windows of the {rate:g} Hz stage of {seconds:g} s of the DeepMimic run", "",
             "| blocks | stage build CPU s | exact blocks build CPU s | Jacobian CPU s (per window ms) "
             "| exact second-order CPU s (per window ms) |", "|---|---|---|---|---|"]
    for split, built, exact_built, jac, second in rows:
        lines.append(f"| {'split' if split else 'default'} | {built:.2f} | {exact_built:.2f} | {jac:.3f} "
                     f"({1000 * jac / n:.2f}) | {second:.3f} ({1000 * second / n:.2f}) |")
    lines += ["", f"SX instructions per window of the Jacobian: default {counts[0]}, split {counts[1]} "
              "(interface + forces with their Jacobian + residual with its partial Jacobians).", "",
              f"Split against default: Jacobian **{j0 / j1:.2f}x** less CPU, exact second-order blocks "
              f"**{s0 / s1:.2f}x**; largest difference relative to the largest entry: Jacobian "
              f"{np.abs(J1 - J0).max() / np.abs(J0).max():.1e}, second-order {np.abs(H1 - H0).max() / np.abs(H0).max():.1e}."]
    return lines


def solve(seconds: float, rate: float, iterations: int) -> list[str]:
    motion = clip("deepmimic_run", seconds)
    runs = {}
    for split in (False, True):
        wall, cpu = time.perf_counter(), time.process_time()
        result = smooth_motion(motion, SmoothOptions(rate_hz=rate, threads=1, contact_split=split,
                                                     max_iterations=iterations,
                                                     continuation_iterations=min(iterations, 60)))
        runs[split] = (time.perf_counter() - wall, time.process_time() - cpu, result)
    lines = [f"## Solve: the first {seconds:g} s of the DeepMimic run to {rate:g} Hz (`smooth_motion`, polish none, "
             f"at most {iterations} IPOPT iterations per solve)", "",
             "| blocks | wall s | CPU s | status | stages: rate Hz, iterations, energy |", "|---|---|---|---|---|"]
    for split, (wall, cpu, r) in runs.items():
        stages = "; ".join(f"{s.rate_hz:g}, {s.iterations}, {s.objective:.10g}" for s in r.stages)
        lines.append(f"| {'split' if split else 'default'} | {wall:.1f} | {cpu:.1f} | {r.status} | {stages} |")
    a, b = runs[False][2], runs[True][2]
    ea, eb = a.stages[-1].objective, b.stages[-1].objective
    lines += ["", f"Final energy relative difference {abs(eb - ea) / abs(ea):.1e} ({ea!r} against {eb!r}); joints at most "
              f"{1000 * np.abs(a.joints - b.joints).max():.3g} mm apart; same iterations per stage: "
              f"{[s.iterations for s in a.stages] == [s.iterations for s in b.stages]}; CPU ratio "
              f"**{runs[False][1] / runs[True][1]:.2f}x** (the machine shared: CPU s, not wall)."]
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.smooth_split", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="blocks: length of the run clip, s (default %(default)s)")
    parser.add_argument("--rate", type=float, default=120.0, help="blocks: stage rate, Hz (default %(default)s)")
    parser.add_argument("--solve-seconds", type=float, default=0.5, help="solve: length, s (default %(default)s)")
    parser.add_argument("--solve-rate", type=float, default=60.0, help="solve: output rate, Hz (default %(default)s)")
    parser.add_argument("--solve-iterations", default="5,150",
                        help="solve: IPOPT iterations per solve, one solve pair per comma-separated value "
                             "(default %(default)s; 150 is the smoother's default)")
    parser.add_argument("--out", type=Path, default=OUT, help="output Markdown (default %(default)s)")
    args = parser.parse_args(argv)
    try:
        caps = [int(v) for v in args.solve_iterations.split(",")]
    except ValueError:
        caps = []
    if not all(v > 0 for v in (args.seconds, args.rate, args.solve_seconds, args.solve_rate, *caps)) or not caps:
        print("error: lengths, rates and --solve-iterations must be positive", file=sys.stderr)
        return 2
    load = os.getloadavg()[0]
    command = " ".join(["python -m bench.smooth_split", *(argv if argv is not None else sys.argv[1:])])
    with blas_threads(1):
        lines = blocks(args.seconds, args.rate)
        for cap in caps:
            lines += [""] + solve(args.solve_seconds, args.solve_rate, cap)
    head = [f"# The contact split against the default blocks (`{command}`)", "",
            f"Code {_code_version()}; one thread; load {load:.1f} -> {os.getloadavg()[0]:.1f} (1 min, the machine "
            "shared: CPU s are the measure). Split: `SmoothOptions.contact_split` (`--contact-split`), the inverse "
            "dynamics' derivatives through its closed-form contact forces (`problems.smooth.split_blocks`); a "
            "measured option, not the default (the same blocks to rounding, not bit for bit).", ""]
    with atomic_path(args.out) as tmp:
        tmp.write_text("\n".join(head + lines) + "\n")
    print("\n".join(head + lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
