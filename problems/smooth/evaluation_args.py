"""Arguments of ``python -m problems.smooth.evaluation`` (:mod:`problems.smooth.evaluation`):
the parser with every option explained, and the cases a job runs (``--only`` or
``--clips`` x ``--variants``, then ``--part``, then ``--reverse``)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from problems.common.cli import Parser
from problems.smooth.cases import parse_part, take_part
from problems.smooth.corpus import CLEAN_CLIPS, CLIP_SECONDS, VARIANTS, CorpusClip


def build_parser(methods: Sequence[str]) -> Parser:
    """The argument parser of ``python -m problems.smooth.evaluation`` (``methods``: every method name)."""
    parser = Parser(prog="python -m problems.smooth.evaluation",
                    description="Run the smoother and the baselines on the seeded corruption corpus and "
                                "score them against the clean clips (issue 12 items 4 and 5). Resumable: "
                                "clips already in --out/clips are skipped.")
    parser.add_argument("--out", required=True, type=Path, help="output directory (e.g. results/smooth)")
    parser.add_argument("--seed", type=int, default=0, help="corpus seed (integer >= 0; default 0)")
    parser.add_argument("--clips", default=",".join(CLEAN_CLIPS),
                        help=f"comma-separated clean clips to corrupt (default all: {','.join(CLEAN_CLIPS)})")
    parser.add_argument("--variants", default=",".join(VARIANTS),
                        help=f"comma-separated corpus variants (default all: {','.join(VARIANTS)})")
    parser.add_argument("--methods", default=",".join(methods),
                        help=f"comma-separated methods (default all: {','.join(methods)})")
    parser.add_argument("--redo", action="store_true",
                        help="recompute clips that already have a file in --out/clips (default: skip them, "
                             "computing only methods they lack)")
    parser.add_argument("--rate", type=float, default=None,
                        help="smoother output rate in Hz (default: SmoothOptions' 120 Hz); a clip file made at "
                             "another rate gets its smoother row recomputed")
    parser.add_argument("--threads", type=int, default=None,
                        help="threads the smoother evaluates its Hessian blocks on (integer >= 1; default: "
                             "SmoothOptions'; the results do not depend on it; 1 in a shared job slot)")
    parser.add_argument("--video", default="deepmimic_jump-global",
                        help="corpus clip whose smoother result is rendered to <clip>.mp4 ('' for none)")
    parser.add_argument("--no-plots", action="store_true",
                        help="skip every figure: the smoother's per-clip plots and the bar figures (--replot draws "
                             "the bars later)")
    parser.add_argument("--replot", action="store_true",
                        help="only rebuild the tables and bar figures from --out/clips; evaluates nothing")
    parser.add_argument("--seconds", type=float, default=None,
                        help=f"length of each corpus clip in s (default {CLIP_SECONDS:g}); a shorter corpus "
                             "smoke-tests a run, only with --clips that can be cut (not the force-plate walk)")
    parser.add_argument("--only", default="",
                        help="comma-separated corpus cases to run, in this order (e.g. deepmimic_walk-global); "
                             "replaces --clips/--variants")
    parser.add_argument("--part", default="1/1",
                        help="k/n: run only the cases at positions k, k+n, ... of those chosen (1-based; default 1/1)")
    parser.add_argument("--reverse", action="store_true",
                        help="walk the chosen cases from the last (a second job on the same --out then meets "
                             "the first in the middle; cases claimed by a live job are skipped)")
    parser.add_argument("--budget", type=float, default=None,
                        help="seconds after the start past which no further case is started (default: none); "
                             "the cases left are reported and stay 'not run'")
    return parser


def chosen_cases(corpus: Sequence[CorpusClip], clips: Sequence[str], variants: Sequence[str], args,
            parser: Parser) -> list[CorpusClip]:
    """The cases of this job: --only (or --clips x --variants), then --part, then --reverse."""
    by_name = {c.name: c for c in corpus}
    if args.only:
        names = [n for n in args.only.split(",") if n]
        unknown = [n for n in names if n not in by_name]
        if unknown or not names:
            parser.error(f"unknown or empty --only {', '.join(unknown) or '(empty)'} (cases: {', '.join(by_name)})")
        chosen = [by_name[n] for n in dict.fromkeys(names)]
    else:
        chosen = [c for name in clips for v in variants for c in corpus
                  if c.clean_name == name and c.variant == v]                 # in the order asked
    try:
        part, parts = parse_part(args.part)
    except ValueError as exc:
        parser.error(str(exc))
    chosen = take_part(chosen, part, parts)
    return chosen[::-1] if args.reverse else chosen
