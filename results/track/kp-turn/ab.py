"""AW video cases with the walker's heading turned by its step's placement (issue 13 item 6, the
turning walk; ``problems/track/priors/step_turn.py``, a measured option):
``python results/track/kp-turn/ab.py OUT_DIR SPEC...``.

Each SPEC is ``CLIP:VARIANT``, CLIP one of walk, opensim_walk, turning_walk, VARIANT ``default`` or
``+``-joined changes: ``step=G`` (every walker prior ``run_case`` builds gets ``step_turn = G``),
``sole=PX`` (every ``ImageLikelihood`` built with ``sole_sd_px=PX``), ``ground=SD`` (the walker's
likelihood wrapped in ``above_ground.AboveGround(sigma_m=SD)``: no sole point under the ground),
``oracle=1`` (a diagnostic: the heading row's spring, ``WalkerPrior.couple_torso``, pulls torso_up towards the
truth's hip yaw of the frame being tracked instead of the walker's plane heading, in the prior and in the
moves; at each strike the plane then takes it: the heading the tracker would need, given), ``seed=N`` (render and filter
seed, default 0). The case is ``evaluation.run_case`` exactly as ``results/track/video-turn/ab.py``
runs it (AW, 100 particles, no look-ahead, one sweep per annealing stage: the committed video
cases' settings). One JSON line per case is appended to OUT_DIR/ab.jsonl as it ends (a SPEC already
there is skipped), and the filter's MAP path is kept under OUT_DIR/<spec>/ (``run_case(keep_dir)``).
"""

import json
import sys

import numpy as np
from dataclasses import replace
from pathlib import Path

import problems.track.evaluation as evaluation
import problems.track.likelihood_image as likelihood_image
import problems.track.pipeline as pipeline
from problems.track.above_ground import AboveGround
from problems.track.synthetic_clips import make_clip


def _set_default(name: str, value) -> None:
    """Set ImageLikelihood's keyword default ``name`` (restored by the caller)."""
    init = likelihood_image.ImageLikelihood.__init__
    code, old = init.__code__, list(init.__defaults__)
    old[code.co_varnames.index(name) - (code.co_argcount - len(old))] = value
    init.__defaults__ = tuple(old)


def _install_oracle(clip, make_prior) -> None:
    """The ``oracle=1`` variant: ``evaluation.make_prior`` and ``pipeline.TrackerModel`` patched (the
    caller restores both)."""
    names = list(clip.motion.names)
    X = np.asarray(clip.motion.positions)
    d = X[:, names.index("l_hip")] - X[:, names.index("r_hip")]
    yaw = np.unwrap(np.arctan2(d[:, 1], d[:, 0]) - np.pi / 2)  # rad, the truth's hips' facing
    frame = {"t": 0}
    propagate, move = pipeline.TrackerModel.propagate, pipeline.TrackerModel.move

    def on_propagate(self, state, t, rng):
        frame["t"] = t
        return propagate(self, state, t, rng)

    def on_move(self, t, *a, **k):
        frame["t"] = t
        return move(self, t, *a, **k)
    pipeline.TrackerModel.propagate, pipeline.TrackerModel.move = on_propagate, on_move

    def patched(name, *a, **k):
        prior, extra = make_prior(name, *a, **k)
        if hasattr(prior, "couple_torso"):
            own = prior.couple_torso
            prior.couple_torso = lambda arrays, heading: own(
                arrays, np.full(np.shape(heading), yaw[min(frame["t"], len(yaw) - 1)]))
        return prior, extra
    evaluation.make_prior = patched


def run(spec: str, out_dir: Path) -> dict:
    """One case record (``run_case``'s) for ``spec``."""
    clip_name, variant = spec.split(":", 1)
    make_prior, defaults = pipeline.make_prior, likelihood_image.ImageLikelihood.__init__.__defaults__
    tracking_likelihood = pipeline.tracking_likelihood
    model_methods = pipeline.TrackerModel.propagate, pipeline.TrackerModel.move
    seed = 0
    try:
        for change in ([] if variant == "default" else variant.split("+")):
            key, _, value = change.partition("=")
            if key == "step":
                def patched(name, *a, gain=float(value), **k):
                    prior, extra = make_prior(name, *a, **k)
                    if hasattr(prior, "step_turn"):
                        prior.step_turn = gain
                    return prior, extra
                evaluation.make_prior = patched
            elif key == "ground":
                def wrapped(name, likelihood, sd=float(value)):
                    inner = tracking_likelihood(name, likelihood)
                    return inner if name == "kinematic" else AboveGround(inner, sd)
                evaluation.tracking_likelihood = wrapped
            elif key == "oracle":
                _install_oracle(make_clip(clip_name), make_prior)
            elif key == "seed":
                seed = int(value)
            elif key == "sole":
                _set_default("sole_sd_px", float(value))
            else:
                raise SystemExit(f"unknown variant {change!r}")
        keep = out_dir / spec.replace(":", "_").replace("=", "").replace("+", "_")
        case = evaluation.run_case(make_clip(clip_name), "video", "anthropomorphic", 100, seed, tau=-1,
                                   annealing=replace(pipeline.ANNEALING, moves=1), keep_dir=keep)
    finally:
        evaluation.make_prior, evaluation.tracking_likelihood = make_prior, tracking_likelihood
        pipeline.TrackerModel.propagate, pipeline.TrackerModel.move = model_methods
        likelihood_image.ImageLikelihood.__init__.__defaults__ = defaults
    case["spec"] = spec
    return case


def main(out: str, specs: list[str]) -> int:
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "ab.jsonl"
    done = {json.loads(line)["spec"] for line in path.read_text().splitlines()} if path.exists() else set()
    for spec in specs:
        if spec in done:
            continue
        case = run(spec, out_dir)
        print(f"{spec}: abs / rel {case['abs_mm']:.1f} / {case['rel_mm']:.1f} mm, {case['seconds']:.0f} s, "
              f"status {case['status']}, lost at {case['lost_at_frame']}", flush=True)
        with path.open("a") as f:
            f.write(json.dumps(case) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], sys.argv[2:]))
