"""Issue 13 item 6, the video half: the image-likelihood cases of
``problems.track.evaluation`` (the same renders, start and filter: ``evaluation.run_case``
with kind "video") for any priors, resumable per case, reported after every case, so a run
cut short by its time budget still leaves a table of the finished cases.

``python -m problems.track.video_cases --out results/track/video-<commit> --particles 100
--priors anthropomorphic kinematic``: per prior and clip (walk, opensim_walk, turning_walk
by default) ``cases/<clip>_video_<prior>.json`` (per-frame errors, timings), then
``metrics.json`` / ``metrics.csv`` / ``table.md`` of all finished cases with the targets
(pelvis-relative <= 70 mm, absolute <= 120 mm, ``evaluation_report.TARGETS_MM``) and the
cases not run. Errors: HumanEva-style mean 3D joint error (mm) over the joints the tracker
and the truth share, absolute and pelvis-relative.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Sequence

from problems.common.atomic import atomic_path
from problems.common.cli import Parser, output_dir_problem

CLIP_NAMES = ("walk", "opensim_walk", "turning_walk")


def _commit() -> str:
    """The git commit of this source tree (``unknown`` outside a checkout)."""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).parent, text=True,
                              capture_output=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def report(out: Path, planned: Sequence[tuple[str, str]], command: str, commit: str) -> dict:
    """metrics.json, metrics.csv and table.md of the finished cases among ``planned``
    (clip, prior) pairs in ``out/cases``; the others are listed as not run."""
    from problems.track.evaluation_report import TARGETS_MM

    rel_t, abs_t = TARGETS_MM["video"]
    rows, missing = [], []
    for clip, prior in planned:
        path = out / "cases" / f"{clip}_video_{prior}.json"
        if not path.exists():
            missing.append(f"{clip}/{prior}")
            continue
        c = json.loads(path.read_text())
        rows.append({"clip": clip, "prior": prior, "particles": c["particles"], "frames": c["frames"],
                     "abs_mm": c["abs_mm"], "rel_mm": c["rel_mm"], "status": c["status"],
                     "ess_median": c["ess_median"], "seconds": c["seconds"],
                     "pass": bool(c["rel_mm"] <= rel_t and c["abs_mm"] <= abs_t)})
    summary = {"command": command, "commit": commit, "targets_mm": {"rel": rel_t, "abs": abs_t},
               "cases": rows, "not_run": missing}
    with atomic_path(out / "metrics.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    keys = ("clip", "prior", "particles", "frames", "abs_mm", "rel_mm", "status", "ess_median", "seconds", "pass")
    csv = [",".join(keys)] + [",".join(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in keys)
                              for r in rows]
    with atomic_path(out / "metrics.csv") as tmp:
        tmp.write_text("\n".join(csv) + "\n")
    md = [f"Video cases (`{command}`, code {commit}); targets: pelvis-relative <= {rel_t:g} mm, "
          f"absolute <= {abs_t:g} mm.", "",
          "| clip | prior | particles | frames | abs (mm) | rel (mm) | N_eff median | seconds | pass |",
          "|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['clip']} | {r['prior']} | {r['particles']} | {r['frames']} | {r['abs_mm']:.0f} | "
           f"{r['rel_mm']:.0f} | {r['ess_median']:.0f} | {r['seconds']:.0f} | {'yes' if r['pass'] else 'no'} |"
           for r in rows]
    md += [f"| {m.split('/')[0]} | {m.split('/')[1]} | | | not run | | | | |" for m in missing]
    with atomic_path(out / "table.md") as tmp:
        tmp.write_text("\n".join(md) + "\n")
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    from problems.track.evaluation import ANNEALING, make_clip, run_case
    from problems.track.pipeline import PRIORS

    p = Parser(prog="python -m problems.track.video_cases", description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="output directory (cases/*.json, metrics.json/.csv, table.md)")
    p.add_argument("--particles", type=int, default=100, help="particles per case (default 100)")
    p.add_argument("--priors", nargs="+", default=["anthropomorphic", "kinematic"], choices=PRIORS,
                   help="motion priors, run in this order (default anthropomorphic kinematic)")
    p.add_argument("--clips", nargs="+", default=list(CLIP_NAMES), choices=CLIP_NAMES,
                   help="rendered clips (default walk opensim_walk turning_walk)")
    p.add_argument("--moves", type=int, default=1,
                   help="Metropolis sweeps per annealing stage (default 1, evaluation's --video-moves; 0: none)")
    p.add_argument("--seed", type=int, default=0, help="seed of the renders and filters (default 0)")
    p.add_argument("--budget", type=float, default=float("inf"),
                   help="seconds from the start after which no further case is started (default: no limit)")
    args = p.parse_args(argv)
    if args.particles < 10 or args.moves < 0 or not args.budget > 0:
        p.error("need --particles >= 10, --moves >= 0 and --budget > 0")
    if problem := output_dir_problem(args.out):
        p.error(problem)
    out = Path(args.out)
    command = "python -m problems.track.video_cases " + " ".join(sys.argv[1:] if argv is None else argv)
    commit = _commit()
    planned = [(clip, prior) for prior in args.priors for clip in args.clips]
    annealing = None if args.moves == 0 else replace(ANNEALING, moves=args.moves)
    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    for clip_name, prior in planned:
        path = out / "cases" / f"{clip_name}_video_{prior}.json"
        if path.exists():
            continue
        if time.perf_counter() - start > args.budget:
            print(f"{clip_name} {prior}: not started (budget of {args.budget:g} s spent)", flush=True)
            continue
        case = run_case(make_clip(clip_name), "video", prior, args.particles, args.seed, tau=-1,
                        annealing=annealing)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(case))
        report(out, planned, command, commit)
        print(f"{clip_name} video {prior}: abs {case['abs_mm']:.0f} mm, rel {case['rel_mm']:.0f} mm, "
              f"{case['seconds']:.0f} s", flush=True)
    summary = report(out, planned, command, commit)
    return 0 if not summary["not_run"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
