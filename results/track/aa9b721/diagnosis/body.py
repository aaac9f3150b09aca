"""python results/track/aa9b721/diagnosis/body.py SEED [BODY]: the occluded walk's two kept filter MAP paths of seed
SEED (results/track/aa9b721/seedS, seed 0 the main directory) refined again (``evaluation_refine.refine_again``,
map_refine's defaults) with another body: BODY "seed0" (seed 0's fitted body, a causal check of the body fit) or
"3s" (the keypoint body fitted over the first 3 s, 30 frames, ``body_fit.keypoint_body``, from the start guess the
evaluation computes); the fitted lengths against seed 0's (%), errors before -> after (mm) and the occlusion summary."""
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from problems.track.body_fit import keypoint_body
from problems.track.evaluation import occlusion_summary
from problems.track.evaluation_refine import refine_again
from problems.track.initialise import best_phase, start_reach, walking_line
from problems.track.pipeline import make_prior
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import make_clip, observations

ROOT = Path(__file__).resolve().parents[1]
seed, which = int(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else "seed0"
where = ROOT / f"seed{seed}" if seed else ROOT
cases = {p: json.loads((where / "cases" / f"occluded_{p}.json").read_text()) for p in ("anthropomorphic", "kinematic")}
body0 = json.loads((ROOT / "cases" / "occluded_anthropomorphic.json").read_text())["body"]
if which == "seed0":
    body = body0
else:
    clip = make_clip("walk", occlude=True)
    obs = observations(clip, "keypoints", JOINT_NAMES, seed, cases["anthropomorphic"]["keypoint_sigma_px"])
    prior, extra = make_prior("anthropomorphic", obs.fps, cases["anthropomorphic"]["height_m"])
    guess = best_phase(prior, obs.likelihood, walking_line(obs.ground, obs.fps), np.random.default_rng(seed),
                       extra=extra, reach_m=start_reach("keypoints"))
    dims, height = keypoint_body(prior, obs, guess, seconds=3.0, n_frames=30)
    body = dataclasses.asdict(dims)
    print(f"3-s body, stature {height:.4f} m:", " ".join(f"{k} {100 * (body[k] / body0[k] - 1):+.1f}" for k in body))
print(f"seed {seed} 1-s body against seed 0's (%):", " ".join(f"{k} {100 * (cases['anthropomorphic']['body'][k] / body0[k] - 1):+.1f}"
                                                         for k in body0))
new = {}
for prior_name, case in cases.items():
    with np.load(where / "paths" / f"walk_occluded_keypoints_{prior_name}_300_s{seed}.npz") as f:
        new[prior_name], _ = refine_again({**case, "body": body}, f["filter_joints"])
    print(f"{prior_name}: abs {case['abs_mm']:.1f} -> {new[prior_name]['abs_mm']:.1f}, rel {case['rel_mm']:.1f} -> "
          f"{new[prior_name]['rel_mm']:.1f} mm")
o = occlusion_summary(new["anthropomorphic"], new["kinematic"], (30, 45), 30.0)
print(f"occluded second: walker {o['walker']['rel_mm']:.1f} vs kinematic {o['kinematic']['rel_mm']:.1f} mm, reduction "
      f"{100 * o['reduction']:.1f} %, walker back under target after {o['walker']['recovery_s']} s")
