"""AW video cases with ImageLikelihood defaults replaced (issue 13 item 6; the sole term's variants):
``python results/track/sole_shadow/ab.py OUT.jsonl SPEC...``.

Each SPEC is ``CLIP`` or ``CLIP:KEY=VALUE[+KEY=VALUE...]`` with CLIP one of walk, opensim_walk,
turning_walk and KEY an ``ImageLikelihood`` keyword (``sole_sd_px``, ``sole_shadow_free``, ...; VALUE a
float), ``seed`` or ``particles`` (default 100). The case is ``evaluation.run_case`` exactly as the committed video cases (AW, 100
particles, seed 0, no look-ahead, one sweep per annealing stage: ``python -m problems.track.evaluation
--video-only --video-particles 100``). One JSON line per case is appended to OUT.jsonl as it ends; a SPEC
already there is skipped (the job resumes). The filter's MAP path and the track of each case are kept in
OUT.jsonl's folder as ``paths/SPEC/`` (``evaluation.path_file``; ``:`` and ``=`` of SPEC as ``_``)."""

import json
import sys
from dataclasses import replace
from pathlib import Path

import problems.track.evaluation as evaluation
import problems.track.likelihood_image as likelihood_image
import problems.track.pipeline as pipeline
from problems.track.synthetic_clips import make_clip


def run(spec: str, keep_dir: Path) -> dict:
    clip_name, _, variant = spec.partition(":")
    init = likelihood_image.ImageLikelihood.__init__
    code, old = init.__code__, init.__defaults__
    names = code.co_varnames[code.co_argcount - len(old):code.co_argcount]
    new, seed, particles = list(old), 0, 100
    for change in filter(None, variant.split("+")):
        key, value = change.split("=")
        if key == "seed":
            seed = int(value)
        elif key == "particles":
            particles = int(value)
        elif key in names:
            new[names.index(key)] = float(value)
        else:
            raise SystemExit(f"unknown keyword {key!r} (ImageLikelihood's: {names})")
    init.__defaults__ = tuple(new)
    try:
        case = evaluation.run_case(make_clip(clip_name), "video", "anthropomorphic", particles, seed, tau=-1,
                                   annealing=replace(pipeline.ANNEALING, moves=1), keep_dir=keep_dir)
    finally:
        init.__defaults__ = old
    case["spec"] = spec
    return case


def main(out: str, specs: list[str]) -> int:
    path = Path(out)
    done = {json.loads(line)["spec"] for line in path.read_text().splitlines()} if path.exists() else set()
    for spec in specs:
        if spec in done:
            continue
        case = run(spec, path.parent / "paths" / spec.replace(":", "_").replace("=", "_"))
        print(f"{spec}: abs / rel {case['abs_mm']:.1f} / {case['rel_mm']:.1f} mm, {case['seconds']:.0f} s, "
              f"status {case['status']}, lost at {case['lost_at_frame']}", flush=True)
        with path.open("a") as f:
            f.write(json.dumps(case) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], sys.argv[2:]))
