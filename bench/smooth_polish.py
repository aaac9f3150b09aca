"""The smoother's last-stage polish side by side (issue 12 items 1 and 6): the same clip
smoothed with each ``SmoothOptions.polish`` in one job.

``python -m bench.smooth_polish [--clip PATH] [--seconds S] [--rate HZ] [--polish none,newton,exact]
[--iterations N] [--out PATH]`` runs :func:`problems.smooth.smoother.smooth_motion` on the clip
(default the shared OpenSim walk of ``tests/data``; ``--seconds``: its first S seconds) once
per polish mode (``none``: no second phase; ``exact``: the command's default), one thread, and records per run:
status and reason, wall and CPU seconds (whole smoothing, this process), each stage's
status, iterations, energy and remaining decrease (energy units), and how far the result's
joints are from the first mode's (mm: largest and RMS over joints and frames).

Writes ``results/bench/smooth_polish.json`` and ``.md`` atomically; ``--report-only``
rewrites the ``.md`` from the json. The record's ``code`` is HEAD at the run's start (the
first committed record, written by 41638b6's code, has ``code_written`` instead: HEAD when it
was written; its job log, ``results/bench/smooth_polish_job.log``, names the code at its start).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import subprocess
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth.foot_compare import cut
from problems.smooth.smoother import SmoothOptions, smooth_motion
from problems.smooth.stage import POLISHES

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "bench" / "smooth_polish.json"


def run(motion: Motion, rate: float, polish: str | None, iterations: int) -> tuple[dict, np.ndarray]:
    """One smoothing of ``motion`` at ``rate`` Hz with ``polish`` (None: none): its record
    (module docstring) and its joints (T, 22, 3) in m."""
    lines: list[str] = []
    wall, cpu = time.perf_counter(), time.process_time()
    result = smooth_motion(motion, SmoothOptions(rate_hz=rate, threads=1, polish=polish, polish_iterations=iterations),
                           progress=lines.append)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    record = {"polish": polish or "none", "status": result.status, "reason": result.reason, "wall_s": wall,
              "cpu_s": cpu, "iterations": result.iterations, "energy": float(sum(result.energy.values())),
              "progress": lines,
              "stages": [{"rate_hz": s.rate_hz, "frames": s.n_frames, "status": s.solver_status,
                          "iterations": s.iterations, "energy": s.objective, "wall_s": s.wall_time_s,
                          "remaining": s.remaining_decrease if math.isfinite(s.remaining_decrease) else None}
                         for s in result.stages]}
    return record, np.asarray(result.joints)


def markdown(r: dict) -> str:
    """The record as markdown (every number from it)."""
    code = (f"Code {r['code']}" if "code" in r else
            f"HEAD {r['code_written']} when the record was written (the code at the run's start: smooth_polish_job.log)")
    lines = [f"# The last stage's polish side by side (`{r['command']}`)", "",
             f"{code}, one thread, the machine shared (load {r['load'][0]:.1f} -> {r['load'][1]:.1f}); "
             f"{r['frames']} input frames at {r['fps']:g} Hz, output {r['rate']:g} Hz, polish cap {r['iterations']} "
             "iterations. Remaining: the exact Newton decrement where the stage was certified or the polish "
             "ended (inf: the exact Hessian not positive definite), else the Gauss-Newton one; joints: distance "
             f"from the `{r['runs'][0]['polish']}` run's result.", "",
             "| polish | status | wall s | CPU s | iterations | energy | last stage | remaining | joints max / RMS mm |",
             "|---|---|---|---|---|---|---|---|---|"]
    for run_ in r["runs"]:
        last = run_["stages"][-1]
        remaining = "inf" if last["remaining"] is None else f"{last['remaining']:.4g}"
        lines.append(f"| {run_['polish']} | {run_['status']} | {run_['wall_s']:.1f} | {run_['cpu_s']:.1f} | "
                     f"{run_['iterations']} | {run_['energy']:.6g} | {last['status']} ({last['iterations']} it) | "
                     f"{remaining} | {run_['joints_max_mm']:.2f} / {run_['joints_rms_mm']:.2f} |")
    for run_ in r["runs"]:
        lines += ["", f"`{run_['polish']}`: {run_['reason'] or 'solved'}", ""]
        lines += ["    " + line for line in run_["progress"]]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring); returns the exit status (2: bad arguments)."""
    ap = argparse.ArgumentParser(prog="python -m bench.smooth_polish", description=__doc__.splitlines()[0])
    ap.add_argument("--clip", default=str(ROOT / "tests" / "data" / "opensim_gait2354_walk.h5"))
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--rate", type=float, default=60.0)
    ap.add_argument("--polish", default="none,newton")
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--report-only", action="store_true", help="rewrite the .md from the json of --out")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.report_only:
        r = json.loads(out.read_text())
        with atomic_path(out.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(r))
        return 0
    modes = [m.strip() for m in args.polish.split(",") if m.strip()]
    bad = [m for m in modes if m != "none" and m not in POLISHES]
    if not modes or bad or args.iterations < 1:
        ap.error(f"--polish takes none or {', '.join(POLISHES)}; --iterations >= 1")
    load0 = float(Path("/proc/loadavg").read_text().split()[0])
    code = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    motion = read_motion(args.clip)
    if args.seconds:
        motion = cut(motion, args.seconds)
    runs, joints = [], []
    for mode in modes:
        record, J = run(motion, args.rate, None if mode == "none" else mode, args.iterations)
        runs.append(record)
        joints.append(J)
        d = np.linalg.norm(J - joints[0], axis=-1) * 1000
        record["joints_max_mm"], record["joints_rms_mm"] = float(d.max()), float(np.sqrt(np.mean(d**2)))
        print(f"{mode}: {record['status']} {record['wall_s']:.1f} s", flush=True)
    command = (f"python -m bench.smooth_polish --rate {args.rate:g} --polish {','.join(modes)} --iterations {args.iterations}"
               + (f" --seconds {args.seconds:g}" if args.seconds else "")
               + (f" --clip {args.clip}" if args.clip != ap.get_default("clip") else ""))
    r = {"command": command, "runs": runs, "rate": args.rate, "iterations": args.iterations,
         "frames": motion.n_frames, "fps": motion.fps,
         "code": code,
         "load": (load0, float(Path("/proc/loadavg").read_text().split()[0])), "machine": platform.platform()}
    with atomic_path(out) as tmp:
        tmp.write_text(json.dumps(r, indent=1, allow_nan=False) + "\n")
    with atomic_path(out.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(r))
    print(markdown(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
