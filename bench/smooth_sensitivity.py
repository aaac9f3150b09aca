"""Benchmark: how far the smoother's default result moves when its input moves by rounding
(issue 12 items 6-7: is a change that is the same to rounding, such as the contact split of
``results/bench/smooth_split.md``, the same result?).

``python -m bench.smooth_sensitivity [--seconds 1] [--rate 120] [--perturb 1e-9] [--seed 0]
[--reference]``: ``smooth_motion`` with the default options (``--polish none``, one thread) on
the first S s of the DeepMimic run with every observed coordinate moved by N(0, perturb^2) m
(seeded), and with ``--reference`` also on the clip as it is: wall and CPU s, status,
iterations and energy per stage (and with ``--reference`` the final energies' relative
difference and the joints' largest distance). Writes ``results/bench/smooth_sensitivity.md``
atomically.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from bench.smooth import _code_version, clip
from problems.common.atomic import atomic_path
from problems.smooth.smoother import SmoothOptions, smooth_motion

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth_sensitivity.md"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.smooth_sensitivity", description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="length of the run clip, s (default %(default)s)")
    parser.add_argument("--rate", type=float, default=120.0, help="output rate, Hz (default %(default)s)")
    parser.add_argument("--perturb", type=float, default=1e-9, help="std of the input's perturbation, m (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="the perturbation's seed (default %(default)s)")
    parser.add_argument("--reference", action="store_true", help="also smooth the clip unperturbed")
    parser.add_argument("--out", type=Path, default=OUT, help="output Markdown (default %(default)s)")
    args = parser.parse_args(argv)
    if not (args.seconds > 0 and args.rate > 0 and args.perturb >= 0):
        print("error: --seconds and --rate must be positive, --perturb not negative", file=sys.stderr)
        return 2
    load = os.getloadavg()[0]
    motion = clip("deepmimic_run", args.seconds)
    noise = np.random.default_rng(args.seed).normal(0.0, args.perturb, np.shape(motion.positions))
    moved = replace(motion, positions=np.asarray(motion.positions) + noise)
    runs = {}
    for name, m in ((("reference", motion),) if args.reference else ()) + (("perturbed", moved),):
        wall, cpu = time.perf_counter(), time.process_time()
        result = smooth_motion(m, SmoothOptions(rate_hz=args.rate, threads=1))
        runs[name] = (time.perf_counter() - wall, time.process_time() - cpu, result)
    command = " ".join(["python -m bench.smooth_sensitivity", *(argv if argv is not None else sys.argv[1:])])
    lines = [f"# The default result under a rounding-sized change of its input (`{command}`)", "",
             f"Code {_code_version()}; the first {args.seconds:g} s of the DeepMimic run to {args.rate:g} Hz, "
             f"`smooth_motion` with the default options (polish none, one thread); perturbed: every observed "
             f"coordinate + N(0, ({args.perturb:g} m)^2), seed {args.seed}; load {load:.1f} -> "
             f"{os.getloadavg()[0]:.1f} (1 min, the machine shared).", "",
             "| input | wall s | CPU s | status | stages: rate Hz, iterations, energy |", "|---|---|---|---|---|"]
    for name, (wall, cpu, r) in runs.items():
        stages = "; ".join(f"{s.rate_hz:g}, {s.iterations}, {s.objective!r}" for s in r.stages)
        lines.append(f"| {name} | {wall:.1f} | {cpu:.1f} | {r.status} | {stages} |")
    if args.reference:
        a, b = runs["reference"][2], runs["perturbed"][2]
        ea, eb = a.stages[-1].objective, b.stages[-1].objective
        lines += ["", f"Final energy relative difference {abs(eb - ea) / abs(ea):.1e}; joints at most "
                  f"{1000 * np.abs(a.joints - b.joints).max():.3g} mm apart."]
    with atomic_path(args.out) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
