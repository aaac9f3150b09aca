"""Benchmark: the smoother's per-window blocks as compiled C against CasADi's VM (issue 12 item 6).

``python -m bench.smooth_compile`` builds the per-window block Functions of the 120 Hz stage
of the first 4 s of the DeepMimic run (481 frames; the default options; :func:`problems.smooth.
hessian.window_functions`: frame, pair, dynamics_z and the inverse-dynamics Jacobian
jacobian_z) and for each: its SX instructions and generated C (MB); one evaluation of all
its windows in the VM (serial, through buffers as the stage does, the least of ``REPEATS``,
CPU s); then per optimisation level: gcc's compile time (CPU s of the compiler; stopped after
``--timeout`` s wall: "unfinished", its CPU then not counted), the compiled library's evaluation time and its largest
relative difference from the VM's results. Writes ``results/bench/smooth_compile.json`` and
``.md`` atomically after every block. One thread.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from bench.smooth import clip
from problems.common.atomic import atomic_path
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth.hessian import window_functions
from problems.smooth.mapped import Mapped
from problems.smooth.resample import observations_at, resample_poses, stage_times
from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions
from problems.smooth.stage import Stage

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth_compile.json"
REPEATS = 3
BLOCKS = ("frame", "pair", "dynamics_z", "jacobian_z")
THETA = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.7, 0.7])


def compiler() -> str | None:
    """The C compiler on the PATH (gcc, else cc), or None."""
    return shutil.which("gcc") or shutil.which("cc")


def block_inputs(seconds: float, rate: float) -> tuple[dict[str, ca.Function], dict[str, tuple]]:
    """The block Functions of the stage at ``rate`` of the first ``seconds`` of the run and
    their inputs at the kinematic fit's poses (as :class:`problems.smooth.blocks.WindowBlocks`)."""
    motion = clip("deepmimic_run", seconds)
    fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
    o = SmoothOptions()
    t = stage_times((motion.n_frames - 1) / motion.fps, rate)
    q = resample_poses(fit.q, motion.t, t, fit.body.quaternion_offsets)
    stage = Stage(fit.body, motion.names, motion.up, len(t), rate, o.weights, False, o.contact, o.contact_segments,
                  threads=1, certify=False)
    y, w = observations_at(motion.positions, motion.confidence, motion.fps, t)
    p = stage.parameters(y, w, q)
    J, T = len(motion.names), len(t)
    Y, W = p[: 3 * J * T], p[3 * J * T: 4 * J * T]
    blocks = window_functions(stage.fns, fit.body.n_q, fit.body.n_v, J, exact=False)
    Z = Mapped(blocks["dynamics_z"], T - 2, 1, shared=(3,))(q[:-2], q[1:-1], q[2:], THETA)[0][:, 0].copy()
    inputs = {"frame": ((q, THETA, Y, W), (1,)), "pair": ((q[:-1], q[1:], THETA), (2,)),
              "dynamics_z": ((q[:-2], q[1:-1], q[2:], THETA), (3,)), "jacobian_z": ((Z,), ())}
    return blocks, inputs


def _evaluate(fn: ca.Function, args: tuple, shared: tuple) -> tuple[float, list[np.ndarray]]:
    """(least CPU s of ``REPEATS`` evaluations of every window, the results)."""
    n = len(args[0]) if not shared or 0 not in shared else len(args[1])
    mapped = Mapped(fn, n, 1, shared=shared)
    best = float("inf")
    for _ in range(REPEATS):
        start = time.process_time()
        out = mapped(*args)
        best = min(best, time.process_time() - start)
    return best, [o.copy() for o in out]


def compiled_row(fn: ca.Function, args: tuple, shared: tuple, reference: list[np.ndarray], level: str,
                 timeout: float, tmp: str) -> dict:
    """Compile ``fn`` at ``level`` (stopped after ``timeout`` s), then time and compare it."""
    source = os.path.join(tmp, f"{fn.name()}.c")
    library = os.path.join(tmp, f"{fn.name()}_{level}.so")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall = time.perf_counter()
    # its own process group: a timeout stops the compiler proper (cc1) too, not only the driver
    child = subprocess.Popen([compiler(), f"-{level}", "-ffp-contract=off", "-shared", "-fPIC", "-o", library, source,
                              "-lm"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        finished = child.wait(timeout=timeout) == 0
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGTERM)
        child.wait()
        finished = False
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    row = {"level": level, "finished": finished, "compile_wall_s": time.perf_counter() - wall,
           "compile_cpu_s": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime),
           "compile_max_rss_mb": after.ru_maxrss / 1024, "timeout_s": timeout}
    if not finished:
        return row
    cpu, out = _evaluate(ca.external(fn.name(), library), args, shared)
    rel = max(float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)) for a, b in zip(out, reference))
    row.update(eval_cpu_s=cpu, max_relative_difference=rel)
    return row


def markdown(report: dict) -> str:
    lines = [f"# Smoother blocks compiled against the VM (`{report['command']}`)", "",
             f"{report['windows']} windows of the {report['rate_hz']:g} Hz stage of {report['seconds']:g} s of the "
             f"DeepMimic run; code {report['code']}; {report['compiler']}; one thread, CPU s (least of {REPEATS}); "
             f"load {report['load_average_start'][0]:.1f}.", "",
             "| block | instructions | C (MB) | VM s | level | compile CPU s | compiled s | speed-up | max rel. diff |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, b in report["blocks"].items():
        for r in b["compiled"] or [{}]:
            done = r.get("finished")
            lines.append(
                f"| {name} | {b['instructions']} | {b['c_mb']:.1f} | {b['vm_cpu_s']:.4f} | {r.get('level', '-')} | "
                + (f"{r['compile_cpu_s']:.1f}" if done else f"unfinished after {r['compile_wall_s']:.0f} s wall"
                   if r else "-") + " | "
                + (f"{r['eval_cpu_s']:.4f} | x{b['vm_cpu_s'] / r['eval_cpu_s']:.2f} | {r['max_relative_difference']:.1e} |"
                   if done else "- | - | - |"))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.smooth_compile", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="length (s) of the run (default %(default)s)")
    parser.add_argument("--rate", type=float, default=120.0, help="the stage's rate (Hz, default %(default)s)")
    parser.add_argument("--levels", nargs="+", default=["O0", "O1"], choices=["O0", "O1", "O2"],
                        help="gcc optimisation levels (default %(default)s)")
    parser.add_argument("--blocks", nargs="+", default=list(BLOCKS), choices=BLOCKS,
                        help="which blocks (default all)")
    parser.add_argument("--timeout", type=float, default=120.0,
                        help="stop a compile after this many seconds (default %(default)s)")
    parser.add_argument("--out", type=Path, default=OUT, help="output JSON (default %(default)s)")
    args = parser.parse_args(argv)
    if not (args.seconds > 0 and args.rate > 0 and args.timeout > 0):
        print("error: --seconds, --rate and --timeout must be positive", file=sys.stderr)
        return 2
    if compiler() is None:
        print("error: no C compiler (gcc or cc) on the PATH", file=sys.stderr)
        return 2
    from bench.smooth import _code_version
    cc = subprocess.run([compiler(), "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    report = {"command": "python -m bench.smooth_compile " + " ".join(argv if argv is not None else sys.argv[1:]),
              "seconds": args.seconds, "rate_hz": args.rate, "code": _code_version(), "compiler": cc,
              "casadi": ca.__version__, "load_average_start": os.getloadavg(), "blocks": {}}
    functions, inputs = block_inputs(args.seconds, args.rate)
    report["windows"] = int(len(inputs["dynamics_z"][0][0]))
    with tempfile.TemporaryDirectory(prefix="physmotion_bench_compile_") as tmp:
        for name in args.blocks:
            fn = functions[name]
            generator = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
            generator.add(fn)
            generator.generate(tmp + os.sep)
            call, shared = inputs[name]
            vm, reference = _evaluate(fn, call, shared)
            row = {"function": fn.name(), "instructions": int(fn.n_instructions()),
                   "c_mb": os.path.getsize(os.path.join(tmp, f"{fn.name()}.c")) / 1e6, "vm_cpu_s": vm, "compiled": []}
            report["blocks"][name] = row
            for level in args.levels:
                print(f"{name}: -{level}", file=sys.stderr, flush=True)
                row["compiled"].append(compiled_row(fn, call, shared, reference, level, args.timeout, tmp))
                report["load_average_end"] = os.getloadavg()
                with atomic_path(args.out) as out:
                    out.write_text(json.dumps(report, indent=1) + "\n")
                with atomic_path(args.out.with_suffix(".md")) as out:
                    out.write_text(markdown(report))
    print(markdown(report), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
