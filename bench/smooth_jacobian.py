"""Benchmark: the inverse-dynamics Jacobian dy/dz of a smoother window by each AD mode (issue 12 item 6).

The per-window blocks are most of a Gauss-Newton iteration (``results/bench/smooth.md``'s
profile: the gradient, which evaluates them, 1.81 of 2.57 s per 120 Hz iteration of 4 s of the
run), and of them the stacked inverse-dynamics residual's Jacobian in z = (q, v, vdot, theta)
(:func:`problems.smooth.hessian.window_functions`' ``jacobian_z``) has the most instructions.
``python -m bench.smooth_jacobian [--seconds S] [--rate HZ]`` builds it for the stage at
``--rate`` of the first S s of the DeepMimic run (the default options) three ways: forward mode,
one direction per element of z (the package's: ``jtimes`` with the identity), reverse mode, one
adjoint per residual row (``jtimes`` with ``tr=True``), and casadi's ``jacobian`` (its own
choice); for each: SX instructions, build CPU s, one evaluation of every window (serial, the
least of ``REPEATS``, CPU s) and the largest relative difference from forward mode's result;
and the instructions of the residual alone and of forward mode per group of z's columns.
Writes ``results/bench/smooth_jacobian.md`` atomically. One thread.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from bench.smooth import _code_version, clip
from problems.common.atomic import atomic_path
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth.hessian import window_functions
from problems.smooth.mapped import Mapped
from problems.smooth.resample import resample_poses, stage_times
from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions
from problems.smooth.stage import Stage

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth_jacobian.md"
REPEATS = 5
THETA = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.7, 0.7])


def _least_cpu(fn: ca.Function, Z: np.ndarray) -> tuple[float, list[np.ndarray]]:
    mapped = Mapped(fn, len(Z), 1)
    best = float("inf")
    for _ in range(REPEATS):
        start = time.process_time()
        out = mapped(Z)
        best = min(best, time.process_time() - start)
    return best, [o.copy() for o in out]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.smooth_jacobian", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="length of the run clip, s (default %(default)s)")
    parser.add_argument("--rate", type=float, default=120.0, help="stage rate, Hz (default %(default)s)")
    parser.add_argument("--out", type=Path, default=OUT, help="output Markdown (default %(default)s)")
    args = parser.parse_args(argv)
    if not (args.seconds > 0 and args.rate > 0):
        print("error: --seconds and --rate must be positive", file=sys.stderr)
        return 2
    load = os.getloadavg()
    motion = clip("deepmimic_run", args.seconds)
    fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
    o = SmoothOptions()
    t = stage_times((motion.n_frames - 1) / motion.fps, args.rate)
    q = resample_poses(fit.q, motion.t, t, fit.body.quaternion_offsets)
    stage = Stage(fit.body, motion.names, motion.up, len(t), args.rate, o.weights, False, o.contact,
                  o.contact_segments, threads=1, certify=False)
    fns, n_q, n_v = stage.fns, fit.body.n_q, fit.body.n_v
    th, qz, vz, az = ca.SX.sym("theta", len(THETA)), ca.SX.sym("q", n_q), ca.SX.sym("v", n_v), ca.SX.sym("vdot", n_v)
    z = ca.vertcat(qz, vz, az, th)
    _, tau_s, _, rf, rt, _ = fns.inverse(qz, vz, az, th)
    # the residual as window_functions stacks it (with the foot residuals)
    y = ca.cse(ca.vertcat(tau_s, rf / fns.mass, rt / fns.mass,
                          *([fns.foot_inverse(qz, vz, az, th)] if fns.foot is not None else [])))
    nz, rows = z.shape[0], y.shape[0]
    blocks = window_functions(fns, n_q, n_v, len(motion.names), exact=False)
    Z = Mapped(blocks["dynamics_z"], len(t) - 2, 1, shared=(3,))(q[:-2], q[1:-1], q[2:], THETA)[0][:, 0].copy()
    modes = {"forward (the package's)": lambda: ca.jtimes(y, z, ca.DM.eye(nz)),
             "reverse": lambda: ca.jtimes(y, z, ca.DM.eye(rows), True).T,
             "casadi jacobian": lambda: ca.jacobian(y, z)}
    lines = [f"# The inverse-dynamics Jacobian by AD mode (`python -m bench.smooth_jacobian "
             f"{' '.join(argv if argv is not None else sys.argv[1:])}`)", "",
             f"{len(Z)} windows of the {args.rate:g} Hz stage of {args.seconds:g} s of the DeepMimic run; code "
             f"{_code_version()}; one thread, CPU s (least of {REPEATS}); load {load[0]:.1f} at the start (the machine "
             f"shared). z = (q, v, vdot, theta): {nz} columns; residual rows {rows}; the residual alone "
             f"{ca.Function('y', [z], [y]).n_instructions()} instructions.", "",
             "| mode | instructions | build CPU s | evaluation CPU s | per window ms | max rel. diff |", "|---|---|---|---|---|---|"]
    reference = None
    for name, build in modes.items():
        start = time.process_time()
        fn = ca.Function("jacobian_z", [z], [y, ca.densify(build())])
        built = time.process_time() - start
        cpu, out = _least_cpu(fn, Z)
        reference = reference or out
        rel = max(float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)) for a, b in zip(out, reference))
        lines.append(f"| {name} | {fn.n_instructions()} | {built:.2f} | {cpu:.3f} | {1000 * cpu / len(Z):.2f} | {rel:.1e} |")
    lines += ["", "Forward mode per group of z's columns (instructions of those columns alone):", "",
              "| columns | directions | instructions |", "|---|---|---|"]
    groups = {"q": (0, n_q), "v": (n_q, n_q + n_v), "vdot": (n_q + n_v, n_q + 2 * n_v), "theta": (n_q + 2 * n_v, nz)}
    for name, (a, b) in groups.items():
        fn = ca.Function("columns", [z], [ca.densify(ca.jtimes(y, z, ca.DM.eye(nz)[:, a:b]))])
        lines.append(f"| {name} | {b - a} | {fn.n_instructions()} |")
    with atomic_path(args.out) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
