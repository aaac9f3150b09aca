"""Variants of ``heading_refine.refine_headings`` on the filter MAP paths that ``ab.py`` saved,
without the filter: ``python results/track/video-refine/rerun.py [--save DIR] AB_DIR PRIOR 'VARIANTS_JSON' CLIP ...``.

The video observations and the image likelihood (per-part mixtures at the start pose) are
rebuilt exactly as ``evaluation.run_case`` builds them (seed 0: the same phase search and
start pose), the saved path AB_DIR/CLIP_PRIOR.npz is refined with each variant (a dict of
``refine_headings`` keywords; experimental extra keys: ``depth_span_m`` > 0 first shifts the
whole path along the horizontal ray from the camera to the frame-0 pelvis by the best of
-span..+span in ``depth_step_m`` steps, scored over frames 0..``depth_frames``-1; ``image``: a
dict of ImageLikelihood options for the refinement's likelihood, ``heading_check.image_variant``,
e.g. {"sole_sd_px": 2}), and the
abs / rel errors (mm) against the truth are printed as one JSON line per clip and variant
(with the per-strike turns, frames, heels and depth shifts); with ``--save DIR`` each refined path
is written to DIR/CLIP_PRIOR_vI.npz (``path``, (T, J, 3) m; I the variant's index).
"""

import json
import sys
import time
from pathlib import Path

import numpy as np

from problems.track.pipeline import make_prior
from problems.track.heading_check import image_variant
from problems.track.heading_refine import refine_headings
from problems.track.initialise import best_phase, start_pose, start_reach, walking_line
from problems.track.inputs import with_part_models
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import joint_errors, make_clip, observations


def depth_shift(path, likelihood, names, span_m, step_m, frames):
    """The module doc's whole-path shift along the ray: (shifted path, shift m)."""
    pelvis = list(names).index("pelvis")
    ray = (path[0, pelvis] - likelihood.camera.center) * [1.0, 1.0, 0.0]
    ray /= np.linalg.norm(ray)
    shifts = np.arange(-span_m, span_m + 0.5 * step_m, step_m)
    score = np.zeros(len(shifts))
    for f in range(min(frames, len(path))):
        cand = path[f][None] + shifts[:, None, None] * ray
        prev = None if f == 0 else path[f - 1][None] + shifts[:, None, None] * ray
        score += likelihood.log_likelihood(f, cand, names, previous=prev)
    best = float(shifts[int(np.argmax(score))])
    return path + best * ray, best


def main(ab_dir, prior_name, variants, clips, save=None):
    for name in clips:
        clip = make_clip(name)
        obs = observations(clip, "video", JOINT_NAMES, 0)
        height = clip.motion.subject.height_m
        prior, extra = make_prior(prior_name, obs.fps, height, likelihood="video")
        rng = np.random.default_rng(0)
        guess = best_phase(prior, obs.likelihood, walking_line(obs.ground, obs.fps), rng, extra=extra,
                           reach_m=start_reach("video"))
        obs = with_part_models(obs, start_pose(prior, guess, rng, extra), prior.joint_names, height)
        path = np.load(f"{ab_dir}/{name}_{prior_name}.npz")["path"]
        names = prior.joint_names
        truth = np.asarray(clip.motion.positions)
        a, r, _ = joint_errors(path, names, truth, clip.motion.names)
        print(json.dumps({"clip": name, "variant": "filter", "abs_mm": float(a.mean()), "rel_mm": float(r.mean())}),
              flush=True)
        for index, variant in enumerate(variants):
            start, kw, shift = time.perf_counter(), dict(variant), None
            span, step, frames = kw.pop("depth_span_m", 0.0), kw.pop("depth_step_m", 0.05), kw.pop("depth_frames", 30)
            lik = image_variant(obs.likelihood, **kw.pop("image")) if "image" in kw else obs.likelihood
            p = path
            if span > 0:
                p, shift = depth_shift(p, lik, names, span, step, frames)
            res = refine_headings(p, lik, names, camera_center=lik.camera.center, **kw)
            a, r, _ = joint_errors(res.joints, names, truth, clip.motion.names)
            print(json.dumps({"clip": name, "variant": variant, "abs_mm": float(a.mean()), "rel_mm": float(r.mean()),
                              "shift_m": shift, "turns_deg": res.turns_deg, "frames": res.frames,
                              "heels": res.heels, "shifts_m": res.shifts_m,
                              "seconds": time.perf_counter() - start}), flush=True)
            if save is not None:
                Path(save).mkdir(parents=True, exist_ok=True)
                np.savez_compressed(f"{save}/{name}_{prior_name}_v{index}.npz", path=res.joints)
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    out = None
    if args[:1] == ["--save"]:
        out, args = args[1], args[2:]
    raise SystemExit(main(args[0], args[1], json.loads(args[2]), args[3:], save=out))
