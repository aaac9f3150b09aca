"""One corpus case solved as the evaluation solves it (issue 12 item 5's diagnoses:
:mod:`problems.smooth.grf_check`, :mod:`problems.smooth.accel_where`,
:mod:`problems.smooth.truth_check`): the corpus clip of a case name (seed, whole clip), the
smoother's default options with weights replaced, the solve with its summary line, and the
command line those diagnoses share (a case solved, or the per-frame arrays of an earlier
``--save`` loaded)."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping, Sequence

import numpy as np

from problems.common.cli import Parser, name_values

if TYPE_CHECKING:
    from problems.smooth.corpus import CorpusClip
    from problems.smooth.result import SmoothResult
    from problems.smooth.smoother import SmoothOptions


def default_options(rate_hz: float, iterations: int, threads: int,
                    weights: Mapping[str, float] | None = None) -> SmoothOptions:
    """The smoother's default options at ``rate_hz``, with scalar fields of its default
    :class:`problems.smooth.weights.Weights` (given at 30 Hz) replaced by ``weights``
    (name -> value); raises ValueError for a name that is not such a field or a bad value."""
    from problems.smooth import smoother
    options = smoother.SmoothOptions(rate_hz=rate_hz, max_iterations=iterations, threads=threads)
    for name in weights or {}:
        if name == "rate_hz" or not isinstance(getattr(options.weights, name, None), (int, float)):
            raise ValueError(f"--weight {name}: not a number field of the smoother's Weights")
    return replace(options, weights=replace(options.weights, **dict(weights or {})))


def build_case(case: str, seed: int = 0) -> CorpusClip:
    """The corpus clip (:class:`problems.smooth.corpus.CorpusClip`) ``case`` of ``seed``, whole."""
    from problems.mocap.motion_file import read_motion
    from problems.smooth.corpus import DATA_DIR, build_clip

    clean_name, _, variant = case.rpartition("-")
    if not (DATA_DIR / f"{clean_name}.h5").exists():
        raise ValueError(f"{case}: not a corpus case (no clean clip {clean_name!r})")
    return build_clip(read_motion(DATA_DIR / f"{clean_name}.h5"), clean_name, variant, seed)


def solve(clip: CorpusClip, rate_hz: float, threads: int,
          weights: Mapping[str, float] | None = None) -> tuple[SmoothResult, str]:
    """Smooth the corpus clip ``clip`` (:func:`build_case`) with the evaluation's options;
    (the SmoothResult, a line with the solver's stages and the evaluation's metrics)."""
    from problems.smooth import smoother
    from problems.smooth.metrics import output_of_result, score

    m = clip.motion
    options = default_options(rate_hz, smoother.SmoothOptions().max_iterations, threads, weights)
    result = smoother.smooth_motion(m, options)
    row = score(output_of_result(result, m), m, clip.root_relative)
    head = (f"{clip.name} ({m.n_frames} frames at {m.fps:g} Hz), smoother at {rate_hz:g} Hz"
            + "".join(f", {k} = {v:g}" for k, v in (weights or {}).items()) + ": "
            + ", ".join(f"{s.rate_hz:g} Hz {s.solver_status} {s.iterations} its" for s in result.stages)
            + f"; status {result.status}; MPJPE {row['mpjpe_mm']:.2f} mm, accel {row['accel_mm']:.2f}, "
            + ", ".join(f"{k} {row[k]:.3f}" for k in sorted(row) if k.startswith("grf_")))
    return result, head


def case_parser(prog: str, description: str, default_case: str, case_help: str) -> Parser:
    """The diagnoses' shared options: ``--case`` (default ``default_case``), ``--rate`` (Hz),
    ``--threads``, ``--weight NAME=VALUE`` (30 Hz units), ``--save``/``--load`` (.npz)."""
    parser = Parser(prog=prog, description=description)
    parser.add_argument("--case", default=default_case, help=f"{case_help} (default %(default)s)")
    parser.add_argument("--rate", type=float, default=60.0, help="smoother output rate, Hz (default %(default)s)")
    parser.add_argument("--threads", type=int, default=1, help="the smoother's Hessian threads (default %(default)s)")
    parser.add_argument("--weight", action="append", metavar="NAME=VALUE",
                        help="replace a number of the smoother's default Weights (30 Hz units); repeatable")
    parser.add_argument("--save", type=Path, help="write the per-frame arrays to this .npz")
    parser.add_argument("--load", type=Path, help="analyse a --save file instead of solving")
    return parser


def case_arrays(parser: Parser, args: argparse.Namespace, keys: Sequence[str], what: str,
                solve_arrays: Callable[[str, float, int, Mapping[str, float]], tuple[dict[str, np.ndarray], str]]
                ) -> tuple[dict[str, np.ndarray], str]:
    """The per-frame arrays (``keys``) and a summary line: read from ``args.load`` (a bad file
    is a one-line error naming ``what``'s --save file, exit 2), or from ``solve_arrays(case,
    rate, threads, weights)`` and then written atomically to ``args.save`` if given."""
    if args.load is not None:
        try:
            with np.load(args.load) as f:
                return {k: f[k] for k in keys}, str(args.load)
        except (OSError, KeyError, ValueError) as exc:
            parser.error(f"{args.load}: not {what} --save file ({exc})")
    if not (math.isfinite(args.rate) and args.rate > 0) or args.threads < 1:
        parser.error("need --rate > 0 and --threads >= 1")
    try:
        arrays, head = solve_arrays(args.case, args.rate, args.threads, name_values(args.weight, "--weight"))
    except ValueError as exc:
        parser.error(str(exc))
    if args.save is not None:
        tmp = args.save.with_name(args.save.name + ".tmp.npz")
        np.savez(tmp, **arrays)
        tmp.replace(args.save)
    return arrays, head
