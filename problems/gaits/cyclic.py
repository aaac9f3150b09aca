"""Find a cyclic walking gait and write it out: ``python -m problems.cyclic_gaits --slope 4.3``.

Kneed Walker (default): the efficient periodic gait of thesis (4.9)-(4.10) for a slope,
speed and step length. Anthropomorphic Walker: the periodic gait and its controls
(kappa, iota) for a speed and step length, thesis (3.14). With every control fixed and
``--limit-cycle``, the limit cycle of either model (speed and step length free).

Writes DIR/gait.h5 (see :mod:`problems.gaits.gait_file`) and DIR/gait.png (and .pdf). Exit status: 0 solved,
1 failed (no convergence, or the re-simulation does not reproduce the gait), 2 bad input.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ocp.transcription import METHODS
from problems.common.cli import FAILED, Parser, fail, name_values, output_dir_problem
from problems.gaits.candidates import candidate_requests, find_candidates
from problems.gaits.gait_file import write_gait
from problems.gaits.judge import RESIM_TOL, Gait, best_gait
from problems.gaits.plots import plot_gait
from problems.gaits.request import GaitRequest
from problems.gaits.walkers import AUTO, KNEE_SEQUENCES, MODELS


def parser() -> Parser:
    p = Parser(
        prog="python -m problems.cyclic_gaits",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
        epilog="example: python -m problems.cyclic_gaits --model anthropomorphic --speed 4 --step-length 0.6 --out out/aw",
    )
    p.add_argument("--model", choices=MODELS, default="kneed", help="walker model (default: kneed)")
    p.add_argument("--slope", type=float, default=0.0, help="ground slope in degrees, positive uphill (default 0)")
    p.add_argument("--speed", type=float, default=5.0, help="target speed in km/h (default 5)")
    p.add_argument("--step-length", type=float, default=0.7, help="target step length in m (default 0.7)")
    p.add_argument("--limit-cycle", action="store_true",
                   help="leave speed and step length free: the limit cycle of fully fixed controls")
    p.add_argument("--kappa", type=float, help="fix the AW hip stiffness kappa")
    p.add_argument("--iota", type=float, help="fix the toe-off impulse iota (either model)")
    p.add_argument("--control", action="append", metavar="NAME=VALUE",
                   help="fix another control, e.g. kH=1.2 (repeatable)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="override a model parameter, e.g. foot_radius=0 (repeatable; SI units, rad)")
    p.add_argument("--method", choices=sorted(METHODS), default="hermite-simpson", help="collocation method")
    p.add_argument("--nodes", type=int, default=0,
                   help="collocation intervals over the step (default: 80 AW, 90 KW)")
    p.add_argument("--knee-sequence", choices=sorted(KNEE_SEQUENCES) + [AUTO], default=AUTO,
                   help="KW knee-limit modes over the step: free (limits never reached), strike (swing knee "
                        "locks before contact), strike-release (and the stance knee releases for push-off); "
                        "auto (default) solves each candidate and keeps the cheapest gait that re-simulates")
    p.add_argument("--out", type=Path, default=Path("gait_out"), help="output directory (default gait_out)")
    p.add_argument("--no-plot", action="store_true", help="skip gait.png")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="processes for the candidate knee sequences of --knee-sequence auto, searched at "
                        "once (default: all cores)")
    return p


def request_from_args(args) -> GaitRequest:
    controls = name_values(args.control, "--control")
    for name in ("kappa", "iota"):
        value = getattr(args, name)
        if value is not None:
            controls[name] = value
    return GaitRequest(
        model=args.model, slope_deg=args.slope,
        speed_kmh=None if args.limit_cycle else args.speed,
        step_length=None if args.limit_cycle else args.step_length,
        fixed_controls=controls, params=name_values(args.param, "--param"),
        method=args.method, nodes=args.nodes, knee_sequence=args.knee_sequence,
    )


def summary(gait: Gait) -> str:
    s = gait.solution
    multipliers = np.abs(gait.floquet)
    stability = (f"{'stable' if gait.stable else 'unstable'} (max |Floquet multiplier| {multipliers.max():.3f})"
                 if multipliers.size else "unknown")
    controls = ", ".join(f"{k}={v:.5g}" for k, v in gait.controls.items())
    lines = [
        f"status        {gait.status}" + (f" - {gait.reason}" if gait.reason else ""),
        f"solver        {s.status}, {s.iterations} iterations, {s.wall_time:.2f} s",
        f"cost          {s.cost:.6g}",
        f"controls      {controls}",
        f"speed         {gait.speed * 3.6:.4f} km/h (re-simulated {gait.resim_speed * 3.6:.4f})",
        f"step length   {gait.step_length:.4f} m (re-simulated {gait.resim_step_length:.4f})",
        f"period        {gait.period:.4f} s",
        f"re-simulation max |x(T+) - x0| = {gait.resim_error:.3g} (tolerance {RESIM_TOL:g}); "
        f"from the transcription's own x0: {gait.transcription_error:.3g}",
        f"stability     {stability}",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.workers < 1:
        fail(f"--workers must be at least 1, got {args.workers}")
    if problem := output_dir_problem(args.out):
        fail(problem)
    try:
        request = request_from_args(args)
        model = request.build_model()
    except ValueError as exc:
        fail(str(exc))
    print(f"searching a {request.model} gait on slope {request.slope_deg:g} deg ...", file=sys.stderr)
    start = time.perf_counter()
    candidates = candidate_requests(request)
    knees = request.walker.has_knees
    if knees:
        print(f"  knee sequences {', '.join(c.knee_sequence for c in candidates)} "
              f"({min(args.workers, len(candidates))} at a time) ...", file=sys.stderr)

    def done(g: Gait) -> None:
        if knees:
            print(f"  knee sequence {g.request.knee_sequence}: {g.status}, cost {g.solution.cost:.6g} "
                  f"({time.perf_counter() - start:.1f} s)", file=sys.stderr)

    gaits = find_candidates(candidates, workers=args.workers, on_done=done)
    gait = best_gait(gaits)
    args.out.mkdir(parents=True, exist_ok=True)
    write_gait(args.out / "gait.h5", gait, model)
    if not args.no_plot:
        plot_gait(args.out / "gait.png", gait, model)
    print(summary(gait))
    if knees:
        print(f"knee sequence {gait.request.knee_sequence}"
              + (f" (of {', '.join(g.request.knee_sequence + ': ' + g.status for g in gaits)})" if len(gaits) > 1 else ""))
    print(f"wrote {args.out / 'gait.h5'}" + ("" if args.no_plot else f" and {args.out / 'gait.png'}")
          + f" ({time.perf_counter() - start:.1f} s in all)")
    return 0 if gait.status == "solved" else FAILED


if __name__ == "__main__":
    sys.exit(main())
