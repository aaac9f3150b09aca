"""Benchmark: where the smoother's time goes per stage, and speed levers side by side (issue 12 item 6).

``python -m bench.smooth_levers --seconds 2 --rate 120 --variants default,no-60hz`` smooths
the first ``--seconds`` of the DeepMimic run (30 Hz data; :func:`bench.smooth.clip`) to
``--rate`` Hz with the smoother's defaults (one Hessian thread), once per variant, in this
process, one after the other (the same machine state: the ratios, not the absolute times,
are the result on a shared machine):

* ``default``: the package's settings (stages 30, 60, 120 Hz);
* ``no-60hz``: fewer stages, the data rate straight to the output rate (30 -> 120 Hz; the
  smoother's ``stage_rates`` replaced here, not in the package);
* ``continuation-30``: the first stage's continuation pass capped at 30 instead of
  ``CONTINUATION_ITERATIONS`` = 60 IPOPT iterations (the option
  ``SmoothOptions.continuation_iterations``, the command's ``--continuation-iterations 30``;
  README: 91 -> 62 iterations on a 0.5 s cut through the 30 Hz stage alone);
* ``blas-none``: OpenBLAS's own thread counts (``SmoothOptions(blas_threads=None)``; the default
  limits every OpenBLAS of the process to ``smoother.BLAS_THREADS`` = 1 during the run:
  :mod:`problems.smooth.blas`);
* ``lag-2``: every stage's IPOPT Hessian evaluated at every second iterate only (the last one
  given in between) and the gradient by reverse mode without the inverse-dynamics Jacobian
  (``Stage(hessian_lag=2)``: :class:`problems.smooth.blocks.ReverseGradient`; the monitor's
  decrements and the certificate stay exact and fresh).

For every IPOPT run of every stage (the continuation pass, the stage's solve, its restarts,
its polish): the rate, frames, iterations and casadi's timers (wall s in the energy, the
gradient with the per-window blocks it shares with the Hessian, the Hessian, the monitor
with its certificates, and IPOPT's own: the rest), so that each stage's time reads as
iterations x cost per iteration; and IPOPT's own timing statistics (``print_timing_statistics``,
read from its standard output): wall s in MUMPS (symbolic and numeric factorisation, back
solves) and the numbers of energy, gradient and Hessian evaluations. Per variant: wall and CPU s, status, energy, the
MPJPE against the clean input (mm) and the joints' distance from the default run's (mm).
Writes ``results/bench/smooth_levers.json`` (``--out``) and ``.md`` atomically after every variant
(``--markdown JSON``: only the ``.md`` from a JSON already written).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

from bench.smooth import _code_version, clip, finite
from problems.common.atomic import atomic_path
from problems.smooth import smoother
from problems.smooth.stage import Stage

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth_levers.json"
VARIANTS = ("default", "no-60hz", "continuation-30", "lag-2", "blas-none")
OPTIONS = {"continuation-30": {"continuation_iterations": 30}, "blas-none": {"blas_threads": None}}
"""The variants that are options of :class:`smoother.SmoothOptions` (the rest: :func:`variant`)."""
TIMERS = ("nlp_f", "nlp_grad_f", "nlp_hess_l", "callback_fun")
BLAS_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")
"""Environment variables that set OpenBLAS's threads where the run does not (``blas-none``), recorded."""


@contextmanager
def variant(name: str) -> Iterator[None]:
    """The smoother as ``name`` says (module docstring), restored afterwards."""
    saved, init = smoother.stage_rates, Stage.__init__
    if name == "no-60hz":
        smoother.stage_rates = lambda data_hz, out_hz, staged=True: (
            [float(out_hz)] if not staged or data_hz >= out_hz else [float(data_hz), float(out_hz)])
    elif name == "lag-2":
        Stage.__init__ = lambda self, *args, **kwargs: init(self, *args, **{**kwargs, "hessian_lag": 2})
    elif name != "default" and name not in OPTIONS:
        raise ValueError(f"unknown variant {name!r}: one of {VARIANTS}")
    try:
        yield
    finally:
        smoother.stage_rates, Stage.__init__ = saved, init


IPOPT_TIMERS = {"factorization": "LinearSystemFactorization", "symbolic": "LinearSystemSymbolicFactorization",
                "backsolve": "LinearSystemBackSolve"}
IPOPT_COUNTS = {"f_evals": "objective function", "grad_evals": "objective gradient", "hess_evals": "Lagrangian Hessian"}


def ipopt_statistics(text: str) -> dict:
    """IPOPT's timing statistics (wall s: ``IPOPT_TIMERS``) and evaluation counts
    (``IPOPT_COUNTS``) from its standard output at print_level 3; None where a line is missing."""
    row: dict = {}
    for key, name in IPOPT_TIMERS.items():
        m = re.search(rf"^\s*{name}\.*:.*wall:\s*([0-9.eE+-]+)\)", text, re.M)
        row[f"{key}_s"] = float(m.group(1)) if m else None
    for key, name in IPOPT_COUNTS.items():
        m = re.search(rf"^Number of {name} evaluations\s*=\s*(\d+)", text, re.M)
        row[key] = int(m.group(1)) if m else None
    return row


@contextmanager
def ipopt_output(out: list[str]) -> Iterator[None]:
    """The process's C-level standard output (IPOPT's) appended to ``out`` as one string
    while inside, instead of printed."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    libc.fflush(None)
    saved = os.dup(1)
    with tempfile.TemporaryFile() as f:
        os.dup2(f.fileno(), 1)
        try:
            yield
        finally:
            libc.fflush(None)
            os.dup2(saved, 1)
            os.close(saved)
            f.seek(0)
            out.append(f.read().decode(errors="replace"))


def _stats(solver, wall: float, iterations: int, text: str) -> dict:
    """One IPOPT run: its wall s, iterations, casadi's timers (wall s) per callback and
    IPOPT's own statistics (:func:`ipopt_statistics` of its output ``text``)."""
    stats = solver.stats()
    row = {"iterations": int(iterations), "status": str(stats.get("return_status", "")), "total_s": wall}
    row.update({f"{k}_s": float(stats.get(f"t_wall_{k}", 0.0)) for k in TIMERS})
    row["ipopt_own_s"] = row["total_s"] - sum(row[f"{k}_s"] for k in TIMERS)
    row.update(ipopt_statistics(text))
    return row


@contextmanager
def recorded_solves(rows: list[dict]) -> Iterator[None]:
    """Append a row per :meth:`Stage.solve` (with a row per IPOPT run in it) while inside;
    every stage built meanwhile asks IPOPT for its timing statistics (print_level 3)."""
    solve, ipopt, init = Stage.solve, Stage._ipopt, Stage.__init__
    runs: list[dict] = []

    def timed_ipopt(self, solver, *args):
        text: list[str] = []
        start = time.perf_counter()
        with ipopt_output(text):
            out = ipopt(self, solver, *args)
        runs.append(_stats(solver, time.perf_counter() - start, out[2], text[0]))
        return out

    def timing_init(self, *args, **kwargs):
        init(self, *args, **{**kwargs, "ipopt": {**(kwargs.get("ipopt") or {}), "print_level": 3,
                                                  "print_timing_statistics": "yes"}})

    def timed_solve(self, *args, **kwargs):
        runs.clear()
        start, cpu = time.perf_counter(), time.process_time()
        solution = solve(self, *args, **kwargs)
        rows.append({"rate_hz": self.rate_hz, "frames": self.T, "certify": self.certify,
                     "wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu,
                     "iterations": solution.iterations, "status": solution.status, "runs": list(runs)})
        return solution

    Stage.solve, Stage._ipopt, Stage.__init__ = timed_solve, timed_ipopt, timing_init
    try:
        yield
    finally:
        Stage.solve, Stage._ipopt, Stage.__init__ = solve, ipopt, init


def run(name: str, seconds: float, rate: float, reference: np.ndarray | None) -> tuple[dict, np.ndarray]:
    """One variant's whole smoother on the clip: (its row, its joints at the output rate)."""
    motion = clip("deepmimic_run", seconds)
    solves: list[dict] = []
    lines: list[str] = []
    load = os.getloadavg()
    start, cpu = time.perf_counter(), time.process_time()
    with variant(name), recorded_solves(solves):
        result = smoother.smooth_motion(motion, smoother.SmoothOptions(rate_hz=rate, threads=1, **OPTIONS.get(name, {})),
                                        progress=lambda line: (lines.append(line), print("   ", line, file=sys.stderr,
                                                                                          flush=True)))
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    at_input = result.joints[::int(round(rate / motion.fps))][:motion.n_frames]
    cols = [result.joint_names.index(n) for n in motion.names]
    mpjpe = 1000 * float(np.nanmean(np.linalg.norm(at_input[:, cols] - motion.positions, axis=2)))
    apart = None if reference is None else 1000 * float(np.mean(np.linalg.norm(result.joints - reference, axis=2)))
    row = {"variant": name, "seconds": wall, "cpu_seconds": cpu, "status": result.status, "reason": result.reason,
           "iterations": result.iterations, "energy": float(sum(result.energy.values())), "mpjpe_input_mm": mpjpe,
           "joints_from_default_mm": apart, "stages": [s.__dict__ for s in result.stages], "solves": solves,
           "progress": lines, "load_average_start_end": [load, os.getloadavg()]}
    return row, result.joints


def _mumps(run_: dict, n: int) -> str:
    """MUMPS's wall s per iteration of one IPOPT run ("-" without IPOPT's statistics)."""
    parts = [run_.get(f"{k}_s") for k in IPOPT_TIMERS]
    return "-" if any(v is None for v in parts) else f"{sum(parts) / n:.2f}"


def _per(run_: dict, key: str, n: int) -> str:
    return "-" if run_.get(key) is None else f"{run_[key] / n:.1f}"


BLAS_LIMIT_COMMIT = "49aef54"
"""The commit that limited OpenBLAS's threads during a run (``SmoothOptions.blas_threads``, 1)."""


def _blas_limit(report: dict) -> int | None:
    """OpenBLAS threads during the report's run (``blas-none`` aside): as recorded, or for a report
    from before the record, 1 where its code descends from ``BLAS_LIMIT_COMMIT`` (git), else None."""
    if "blas_threads" in report:
        return report["blas_threads"]
    root = Path(__file__).resolve().parents[1]
    code = str(report["code"]).split("+")[0]
    after = subprocess.run(["git", "merge-base", "--is-ancestor", BLAS_LIMIT_COMMIT, code], cwd=root,
                           capture_output=True).returncode == 0
    return 1 if after else None


def _threads_sentence(report: dict) -> str:
    """How many threads the run used: one smoother thread, and OpenBLAS's (the run's limit, the environment)."""
    limit = _blas_limit(report)
    run_ = (f"OpenBLAS threads: {limit} during the run except in `blas-none` (`SmoothOptions.blas_threads`)"
            if limit is not None else f"OpenBLAS threads not limited by the run (its code predates "
            f"`SmoothOptions.blas_threads`, {BLAS_LIMIT_COMMIT})")
    if "blas_threads_env" not in report:
        return f"one smoother thread (`--threads 1`); {run_}, the environment's settings not recorded"
    env = ", ".join(f"{k}={v}" for k, v in report["blas_threads_env"].items() if v)
    return (f"one smoother thread (`--threads 1`); {run_}, and from the environment: "
            + (env or "none set (OpenBLAS's default: a thread per core)"))


def markdown(report: dict, json_name: str = "smooth_levers.json") -> str:
    lines = [f"# Smoother time per stage and speed levers (`{report['command']}`)", "",
             f"The first {report['seconds']:g} s of the DeepMimic run (30 Hz) to {report['rate_hz']:g} Hz; code "
             f"{report['code']}, {_threads_sentence(report)}; variants one after the other in one process on the "
             f"shared 2-core machine (compare the ratios). Every number from `results/bench/{json_name}`.", "",
             "| variant | wall s | CPU s | status | iterations | energy | MPJPE vs input mm | joints from default mm |",
             "|---|---|---|---|---|---|---|---|"]
    for r in report["variants"].values():
        apart = "-" if r["joints_from_default_mm"] is None else f"{r['joints_from_default_mm']:.2f}"
        lines.append(f"| {r['variant']} | {r['seconds']:.1f} | {r['cpu_seconds']:.1f} | {r['status']} | "
                     f"{r['iterations']} | {r['energy']!r} | {r['mpjpe_input_mm']:.2f} | {apart} |")
    lines += ["", "Per IPOPT run, in order (wall s; a stage's solves: the first stage's continuation pass, the "
              "stage's solve, its restarts; its runs: Gauss-Newton, then the polish in the last stage; per "
              "iteration = the run's time / its iterations; gradient = the per-window blocks, shared with the "
              "Hessian; monitor = decrements and certificates; solve s = the solve with its end certificate; the first exact Hessian of a stage also builds its exact blocks, 8 s CPU or less; "
              "MUMPS = IPOPT's timing statistics' symbolic + numeric factorisation + back solves, part of IPOPT own; "
              "energies and Hessians = IPOPT's evaluation counts per iteration):", "",
              "| variant | solve | Hz | frames | solve s | run | iterations | run s | s / iteration | energy | "
              "gradient | Hessian | monitor | IPOPT own | MUMPS | energies | Hessians |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in report["variants"].values():
        for i, s in enumerate(r["solves"], 1):
            for k, run_ in enumerate(s["runs"]):
                n = max(run_["iterations"], 1)
                lines.append(f"| {r['variant']} | {i} | {s['rate_hz']:g} | {s['frames']} | {s['wall_s']:.1f} | "
                             f"{'polish' if k else 'Gauss-Newton'} | {run_['iterations']} | {run_['total_s']:.1f} | "
                             f"{run_['total_s'] / n:.2f} | {run_['nlp_f_s'] / n:.2f} | {run_['nlp_grad_f_s'] / n:.2f} | "
                             f"{run_['nlp_hess_l_s'] / n:.2f} | {run_['callback_fun_s'] / n:.2f} | "
                             f"{run_['ipopt_own_s'] / n:.2f} | {_mumps(run_, n)} | {_per(run_, 'f_evals', n)} | "
                             f"{_per(run_, 'hess_evals', n)} |")
    for r in report["variants"].values():
        lines += ["", f"`{r['variant']}`: {r['status']} {r['reason']}", ""] + [f"    {x}" for x in r["progress"]]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.smooth_levers", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="length of the run clip, s (default %(default)s)")
    parser.add_argument("--rate", type=float, default=120.0, help="output rate, Hz (default %(default)s)")
    parser.add_argument("--variants", default=",".join(VARIANTS[:2]),
                        help=f"comma-separated, of {','.join(VARIANTS)}; default first (default %(default)s)")
    parser.add_argument("--out", type=Path, default=OUT, help="output JSON (default results/bench/smooth_levers.json)")
    parser.add_argument("--markdown", type=Path, metavar="JSON",
                        help="only rewrite the .md beside this JSON from its numbers (no run)")
    args = parser.parse_args(argv)
    if args.markdown is not None:
        if not args.markdown.is_file():
            print(f"error: {args.markdown}: no such file", file=sys.stderr)
            return 2
        with atomic_path(args.markdown.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(json.loads(args.markdown.read_text()), args.markdown.name))
        return 0
    names = [v for v in args.variants.split(",") if v]
    if not (args.seconds > 0 and args.rate > 0) or not names or any(v not in VARIANTS for v in names):
        print(f"error: --seconds and --rate must be positive, --variants of {','.join(VARIANTS)}", file=sys.stderr)
        return 2
    report = {"command": "python -m bench.smooth_levers " + " ".join(argv if argv is not None else sys.argv[1:]),
              "seconds": args.seconds, "rate_hz": args.rate, "code": _code_version(), "variants": {},
              "blas_threads_env": {k: os.environ.get(k) for k in BLAS_ENV}, "blas_threads": smoother.BLAS_THREADS}
    reference = None
    for name in names:
        print(f"variant {name}", file=sys.stderr, flush=True)
        row, joints = run(name, args.seconds, args.rate, reference)
        if name == "default":
            reference = joints
        report["variants"][name] = row
        with atomic_path(args.out) as tmp:
            tmp.write_text(json.dumps(finite(report), indent=1, default=float, allow_nan=False) + "\n")
        with atomic_path(args.out.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(report, args.out.name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
