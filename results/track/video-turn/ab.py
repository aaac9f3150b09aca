"""AW video cases with and without the walker's persistent turn rate (issue 13 item 6; a measured
option, ``problems/track/turn_rate.py``): ``python results/track/video-turn/ab.py OUT.jsonl SPEC...``.

Each SPEC is ``CLIP:VARIANT`` with CLIP one of walk, opensim_walk, turning_walk and VARIANT
``default`` (the committed video case: ``evaluation.run_case`` with the AW prior, 100 particles,
seed 0, no look-ahead, one sweep per annealing stage, as ``results/track/video-6991a92``) or
``+``-joined changes of it: ``turn=SD,TAU`` (``turn_rate.with_turn_rate(prior, SD rad/s, TAU s)``
installed on the prior ``run_case`` builds), ``sole=PX`` (every ``ImageLikelihood`` built with
``sole_sd_px=PX``: ``problems/track/sole.py``'s depth cue, as ``results/track/vtest-934d1a1/gate.py``
sets its gate), ``seed=N`` (the render's and the filter's seed, default 0), ``prior=NAME`` (the motion prior,
default anthropomorphic; e.g. kinematic). One JSON line per case is appended to OUT.jsonl as it ends (a
SPEC already there is skipped: the job resumes).
"""

import json
import sys
from dataclasses import replace
from pathlib import Path

import problems.track.evaluation as evaluation
import problems.track.likelihood_image as likelihood_image
import problems.track.pipeline as pipeline
from problems.track.synthetic_clips import make_clip
from problems.track.turn_rate import with_turn_rate


def _set_default(name: str, value) -> tuple:
    """Set ImageLikelihood's keyword default ``name``; returns the old defaults."""
    init = likelihood_image.ImageLikelihood.__init__
    code, old = init.__code__, init.__defaults__
    new = list(old)
    new[code.co_varnames.index(name) - (code.co_argcount - len(old))] = value
    init.__defaults__ = tuple(new)
    return old


def run(spec: str) -> dict:
    clip_name, variant = spec.split(":", 1)
    make_prior, defaults = pipeline.make_prior, likelihood_image.ImageLikelihood.__init__.__defaults__
    seed, prior_name = 0, "anthropomorphic"
    for change in ([] if variant == "default" else variant.split("+")):
        if change.startswith("turn="):
            sd, tau = (float(v) for v in change[len("turn="):].split(","))

            def patched(name, *a, **k):
                prior, extra = make_prior(name, *a, **k)
                return (with_turn_rate(prior, sd, tau) if name != "kinematic" else prior), extra
            evaluation.make_prior = patched
        elif change.startswith("seed="):
            seed = int(change[len("seed="):])
        elif change.startswith("prior="):
            prior_name = change[len("prior="):]
        elif change.startswith("sole="):
            _set_default("sole_sd_px", float(change[len("sole="):]))
        else:
            raise SystemExit(f"unknown variant {change!r}")
    try:
        case = evaluation.run_case(make_clip(clip_name), "video", prior_name, 100, seed, tau=-1,
                                   annealing=replace(pipeline.ANNEALING, moves=1), keep_dir=None)
    finally:
        evaluation.make_prior = make_prior
        likelihood_image.ImageLikelihood.__init__.__defaults__ = defaults
    case["spec"] = spec
    return case


def main(out: str, specs: list[str]) -> int:
    path = Path(out)
    done = {json.loads(line)["spec"] for line in path.read_text().splitlines()} if path.exists() else set()
    for spec in specs:
        if spec in done:
            continue
        case = run(spec)
        print(f"{spec}: abs / rel {case['abs_mm']:.1f} / {case['rel_mm']:.1f} mm, {case['seconds']:.0f} s, "
              f"status {case['status']}, lost at {case['lost_at_frame']}", flush=True)
        with path.open("a") as f:
            f.write(json.dumps(case) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], sys.argv[2:]))
