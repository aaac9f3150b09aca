"""Benchmark: where the exact Hessian's time goes (issue 12 item 6: the polish and the certificate).

``python -m bench.smooth_exact_split [--seconds 0.25] [--rate 120] [--out results/bench/smooth_exact_split.md]``
builds the certified stage of the first ``--seconds`` of the DeepMimic run at ``--rate`` Hz from
the kinematic fit (one Hessian thread, the smoother's OpenBLAS limit) and times, in CPU s,
twice at the start point: the exact second-order blocks' parts
(:class:`problems.smooth.hessian.SecondOrder`: ``dynamics_z``, the inner Hessian
``dynamics_inner`` of the reduced mu . y, ``dynamics_chain``, the numpy composition) and the
whole Gauss-Newton and exact Hessians (:meth:`Stage._assemble`, the per-window blocks given).
Writes the markdown table atomically.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from bench.smooth import _code_version, clip
from problems.common.atomic import atomic_path
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth.blas import blas_threads
from problems.smooth.blocks import multipliers
from problems.smooth.resample import observations_at, resample_poses, stage_times
from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions, initial_environment
from problems.smooth.stage import Stage

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth_exact_split.md"
PARTS = ("dynamics_z", "dynamics_inner", "dynamics_chain", "numpy compose", "Gauss-Newton Hessian", "exact Hessian")


def _cpu(fn, *args):
    start = time.process_time()
    out = fn(*args)
    return time.process_time() - start, out


def measure(seconds: float, rate: float, repeats: int = 2) -> tuple[int, list[dict]]:
    """(windows, one row of CPU s per part per repeat) (module docstring)."""
    motion = clip("deepmimic_run", seconds)
    o = SmoothOptions()
    with blas_threads(o.blas_threads):
        fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
        t = stage_times((motion.n_frames - 1) / motion.fps, rate)
        q = resample_poses(fit.q, motion.t, t, fit.body.quaternion_offsets)
        stage = Stage(fit.body, motion.names, motion.up, len(t), rate, o.weights, False, o.contact,
                      o.contact_segments, max_iterations=1, tolerance=o.tolerance, threads=1, polish=None, certify=True)
        theta, _, _ = initial_environment(stage, q, motion.up, o.contact_segments, o.contact)
        y, w = observations_at(motion.positions, motion.confidence, motion.fps, t)
        p = stage.parameters(y, w, q)
        x = stage.pack(q, theta)
        stage._exact_blocks()
        b = stage._blocks.at(x, p)
        mu = multipliers(b.y, stage.fns.dynamics.size1_out(1), stage._root_curvature)
        h, (q0, q1, q2) = stage._dyn_h, b.windows[:3]
        rows = []
        for _ in range(repeats):
            row = {}
            row["dynamics_z"], (Z, JzT) = _cpu(h._z, q0, q1, q2, b.theta)
            row["dynamics_inner"], (Hz, gz) = _cpu(h._inner, Z[:, 0], mu)
            row["dynamics_chain"], (K,) = _cpu(h._chain, q0, q1, q2, b.theta, gz[:, 0])
            row["numpy compose"], _ = _cpu(lambda: np.matmul(np.matmul(JzT, Hz), JzT.transpose(0, 2, 1)) + K)
            row["Gauss-Newton Hessian"], _ = _cpu(stage._assemble, x, p, "gauss-newton")
            stage._inner = None                           # the exact one fresh, not the kept inner blocks
            row["exact Hessian"], _ = _cpu(stage._assemble, x, p, "exact")
            rows.append(row)
    return len(q0), rows


def main(argv: list[str] | None = None) -> int:
    """The command: time the exact Hessian's parts on a run cut and write the Markdown; exit 0 (2 on bad arguments)."""
    parser = argparse.ArgumentParser(prog="python -m bench.smooth_exact_split", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=0.25, help="length of the run clip, s (default %(default)s)")
    parser.add_argument("--rate", type=float, default=120.0, help="stage rate, Hz (default %(default)s)")
    parser.add_argument("--out", type=Path, default=OUT, help="markdown (default results/bench/smooth_exact_split.md)")
    args = parser.parse_args(argv)
    if not (args.seconds > 0 and args.rate > 0):
        parser.error("--seconds and --rate must be positive")
    load = os.getloadavg()[0]
    windows, rows = measure(args.seconds, args.rate)
    lines = [f"# Where the exact Hessian's time goes (`python -m bench.smooth_exact_split --seconds {args.seconds:g} "
             f"--rate {args.rate:g}`)", "",
             f"{windows} windows of the {args.rate:g} Hz stage of the first {args.seconds:g} s of the DeepMimic run, at "
             f"the kinematic fit; code {_code_version()}, one thread, OpenBLAS limited to "
             f"{SmoothOptions().blas_threads}; CPU s per call; load {load:.1f} at the start (shared 2-core machine).", "",
             "| call | " + " | ".join(PARTS) + " |", "|---|" + "---|" * len(PARTS)]
    for i, row in enumerate(rows, 1):
        lines.append(f"| {i} | " + " | ".join(f"{row[k]:.4f}" for k in PARTS) + " |")
    lines += ["", "Per window (the least call): " + ", ".join(
        f"{k} {1000 * min(r[k] for r in rows) / windows:.2f} ms" for k in PARTS) + "."]
    with atomic_path(args.out) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
