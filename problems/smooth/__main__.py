"""``python -m problems.smooth in.h5 [--out out.h5] [--rate 120] [--threads N] [--polish exact|newton|projected|none]
[--polish-iterations N] [--continuation-iterations N] [--contact-split] [--no-fill-foot-gaps] [--end-frames N] [--plots DIR] [--video out.mp4] [--baselines]``: physically realistic smoothing of a motion file (thesis ch. 6).

Prints one line per stage (rate, frames, iterations, energy, wall time) on stderr, writes
``out.h5`` (:mod:`problems.smooth.output`) and, on request, the figures, the video and the
baselines' scores. Exit status 0: solved; 1: a stage did not converge (the result is still
written, with ``/smooth`` status "failed"); 2: bad input (one-line error, nothing written).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Sequence

from problems.common.atomic import atomic_path
from problems.common.cli import BAD_INPUT, FAILED, Parser, output_dir_problem, output_problem
from problems.mocap.motion import MotionError
from problems.mocap.motion_file import read_motion
from problems.mocap.plausibility import check_motion
from problems.smooth.output import write_result
from problems.smooth.smoother import RESTARTS, SmoothOptions, smooth_motion
from problems.smooth.stage import POLISHES


CLI_POLISH = "exact"
"""The command's last-stage polish (``SmoothOptions.polish``; the library's default is none:
b4c5f8f made it exact for session 12's corpus run, reverted as that run could not finish in the
session). On the shared OpenSim walk at --rate 60 (``python -m bench.smooth_polish --rate 60 --polish none,newton,exact --iterations 40``,
results/bench/smooth_polish.md, one thread, load 9-10): none ends uncertified (128.0 s CPU),
exact certified (decrement 0.031, tolerance 0.137; 149.5 s CPU), newton certified (0.131;
228.8 s CPU); on 0.5 s of the corpus run-global at 30 Hz with Gauss-Newton capped at 15
iterations (one-off) both certified, exact in 19.0 s CPU, newton in 24.2 s. Whole corpus clips
at --rate 60 (results/bench/smooth_polish_corpus.log): opensim_gait2354_walk-global certified
(82 iterations, decrement 0.289), deepmimic_jump-global not (126 with the 40 of the polish: 3.69, tolerance 1.41)."""


def _parser() -> Parser:
    p = Parser(prog="python -m problems.smooth",
               description="Smooth a motion file into a physically realistic motion: poses, ground plane, "
                           "gravity, contact forces and joint torques (thesis ch. 6).")
    p.add_argument("input", help="motion file (HDF5, FORMATS.md); any subset of joints, gaps allowed; "
                                 "root attribute root_relative for pelvis-relative tracks")
    p.add_argument("--out", help="output motion file (default: <input>_smooth.h5 beside the input)")
    p.add_argument("--rate", type=float, default=120.0, help="output frame rate in Hz (default %(default)s)")
    p.add_argument("--max-iterations", type=int, default=SmoothOptions().max_iterations,
                   help="IPOPT iterations per solve (default %(default)s); a stage reports the sum over its solves: the first "
                        "stage's continuation pass (at most --continuation-iterations), the stage's solve and at most "
                        f"{RESTARTS} restarts after an objective stall; the last stage's polish has its own cap "
                        "(--polish-iterations)")
    p.add_argument("--threads", type=int, default=SmoothOptions().threads,
                   help="threads the Hessian blocks are evaluated on (integer >= 1; default %(default)s; "
                        "the result does not depend on it: 1 on a shared machine)")
    p.add_argument("--polish", choices=(*POLISHES, "none"), default=CLI_POLISH,
                   help="continue a last stage the Gauss-Newton run did not certify: IPOPT with the exact or "
                        "projected Hessian, or newton (problems.smooth.polish: modified Newton steps of the exact "
                        "Hessian), checked by the certificate at every iterate; none: no second phase "
                        "(smooth_motion's default; default here %(default)s)")
    p.add_argument("--polish-iterations", type=int, default=SmoothOptions().polish_iterations,
                   help="IPOPT iterations of that second run (default %(default)s)")
    p.add_argument("--continuation-iterations", type=int, default=SmoothOptions().continuation_iterations,
                   help="IPOPT iterations of the first stage's continuation pass (default %(default)s; 30 was measured "
                        "on 0.5 s of the run: not faster, results/bench/smooth_levers.md)")
    p.add_argument("--contact-split", action="store_true",
                   help="take the inverse dynamics' derivatives through the closed-form contact forces "
                        "(SmoothOptions.contact_split: the same to rounding, less CPU; a measured option, "
                        "results/bench/smooth_split.md)")
    p.add_argument("--no-fill-foot-gaps", dest="fill_foot_gaps", action="store_false",
                   help="start from the kinematic fit as it is: do not refit a whole-foot gap's knee and ankle from "
                        "the other leg (SmoothOptions.fill_foot_gaps, the default since 8eca87a; for clips whose legs "
                        "do not move alike, e.g. a one-legged hop)")
    p.add_argument("--end-frames", type=int, choices=(0, 1, 2), default=SmoothOptions().end_frames,
                   help="frames past the clip's end without data, so that the forward-difference inverse dynamics "
                        "covers the last real frames (SmoothOptions.end_frames, problems.smooth.end_frames; a measured "
                        "option; default %(default)s)")
    p.add_argument("--plots", metavar="DIR", help="write the figures (PDF and PNG) into DIR")
    p.add_argument("--video", metavar="OUT.mp4", help="write a side-by-side video of input and result")
    p.add_argument("--baselines", action="store_true",
                   help="also run the baseline filters and score every method against the file's clean "
                        "positions (/reference/joints); scores go to <out>.scores.json")
    return p


def _optional(module: str, name: str, option: str):
    """A function of a module of the evaluation, or exit 2 when it is not there yet."""
    try:
        mod = __import__(module, fromlist=[name])
        return getattr(mod, name)
    except (ImportError, AttributeError):
        print(f"error: {option} is not available yet ({module}.{name} is missing)", file=sys.stderr)
        raise SystemExit(BAD_INPUT) from None


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if not (math.isfinite(args.rate) and args.rate > 0):
        print(f"error: --rate must be a positive number of Hz, got {args.rate}", file=sys.stderr)
        return BAD_INPUT
    if args.max_iterations < 1:
        print(f"error: --max-iterations must be >= 1, got {args.max_iterations}", file=sys.stderr)
        return BAD_INPUT
    if args.polish_iterations < 1:
        print(f"error: --polish-iterations must be >= 1, got {args.polish_iterations}", file=sys.stderr)
        return BAD_INPUT
    if args.continuation_iterations < 1:
        print(f"error: --continuation-iterations must be >= 1, got {args.continuation_iterations}", file=sys.stderr)
        return BAD_INPUT
    if args.threads < 1:
        print(f"error: --threads must be >= 1, got {args.threads}", file=sys.stderr)
        return BAD_INPUT
    plots = _optional("problems.smooth.plots", "write_plots", "--plots") if args.plots else None
    video = _optional("problems.smooth.video", "write_video", "--video") if args.video else None
    if args.baselines:
        baselines = _optional("problems.smooth.baselines", "BASELINES", "--baselines")
        score = _optional("problems.smooth.metrics", "score", "--baselines")
        of_result = _optional("problems.smooth.metrics", "output_of_result", "--baselines")
        of_motion = _optional("problems.smooth.metrics", "output_of_motion", "--baselines")
    source = Path(args.input)
    out = Path(args.out) if args.out else source.with_name(source.stem + "_smooth.h5")
    # unusable outputs are bad input, found before minutes of solving
    problems = [output_problem(out), output_problem(args.video) if args.video else None,
                output_dir_problem(args.plots) if args.plots else None]
    if args.baselines:
        problems.append(output_problem(out.with_suffix(".scores.json")))
    problem = next((p for p in problems if p), None)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return BAD_INPUT
    if out.resolve() == source.resolve():
        print(f"error: {out}: the output would overwrite the input", file=sys.stderr)
        return BAD_INPUT
    try:
        motion = read_motion(source)
        check_motion(motion, "smooth", source)
        if args.baselines and motion.reference_positions is None:
            raise MotionError(f"{source}: --baselines needs clean positions (/reference/joints/positions) to score against")
        options = SmoothOptions(rate_hz=args.rate, max_iterations=args.max_iterations, threads=args.threads,
                                polish=None if args.polish == "none" else args.polish,
                                polish_iterations=args.polish_iterations,
                                continuation_iterations=args.continuation_iterations,
                                contact_split=args.contact_split, fill_foot_gaps=args.fill_foot_gaps,
                                end_frames=args.end_frames)
        result = smooth_motion(motion, options, progress=lambda line: print(line, file=sys.stderr, flush=True))
    except ValueError as error:          # MotionError, SmoothInputError: one line, nothing written
        print(f"error: {str(error).splitlines()[0]}", file=sys.stderr)
        return BAD_INPUT
    write_result(out, result, motion, str(source))
    print(f"{out}: {result.status}{' (' + result.reason + ')' if result.reason else ''}; "
          f"{len(result.t)} frames at {result.fps:g} Hz, {result.iterations} iterations", file=sys.stderr)
    if plots is not None:
        for path in plots(result, motion, Path(args.plots)):
            print(path, file=sys.stderr)
    if video is not None:
        video(result, motion, Path(args.video))
        print(args.video, file=sys.stderr)
    if args.baselines:
        rows = {"smoother": score(of_result(result, motion), motion, motion.root_relative)}
        for name, baseline in baselines.items():
            rows[name] = score(of_motion(baseline(motion)), motion, motion.root_relative)
        finite = {m: {k: (v if not isinstance(v, float) or math.isfinite(v) else None) for k, v in row.items()}
                  for m, row in rows.items()}                     # n/a metrics are null, never NaN tokens
        with atomic_path(out.with_suffix(".scores.json")) as tmp:
            tmp.write_text(json.dumps(finite, indent=1, default=float, allow_nan=False) + "\n")
        for name, row in rows.items():
            print(f"{name:>16}: MPJPE {row['mpjpe_mm']:.1f} mm, accel {row['accel_mm']:.2f} mm/frame^2", file=sys.stderr)
    return 0 if result.status == "solved" else FAILED


if __name__ == "__main__":
    raise SystemExit(main())
