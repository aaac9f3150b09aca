"""python results/track/aa9b721/diagnosis/depth.py: per kept case of results/track/aa9b721 (paths/, seedS/paths/),
the pelvis error along the camera ray (mm, + = too far) of the filter's MAP and of the refined track: whole-clip
mean and sd, 0.5-s block means, with the block means of the absolute and pelvis-relative errors (mm)."""
from pathlib import Path

import numpy as np

from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import joint_errors, make_clip

ROOT = Path(__file__).resolve().parents[1]
for f in sorted(ROOT.glob("**/paths/*.npz")):
    clip_name = f.name.split("_keypoints_")[0]
    clip = make_clip(clip_name.removesuffix("_occluded"), occlude=clip_name.endswith("_occluded"))
    truth, names = np.asarray(clip.motion.positions), list(clip.motion.names)
    pelvis = truth[:, names.index("pelvis")]
    ray = (pelvis - clip.camera.center) / np.linalg.norm(pelvis - clip.camera.center, axis=1, keepdims=True)
    print(f.relative_to(ROOT))
    with np.load(f) as d:
        for key in ("filter_joints", "joints"):
            X = d[key]
            along = np.einsum("tc,tc->t", X[:, 0] - pelvis, ray) * 1000
            absolute, relative, _ = joint_errors(X, JOINT_NAMES, truth, names)
            m = len(X) // 15 * 15
            blocks = lambda v: " ".join(f"{x:+5.0f}" for x in v[:m].reshape(-1, 15).mean(axis=1))  # noqa: E731
            print(f"  {'filter' if key == 'filter_joints' else 'track '}: abs {absolute.mean():5.1f} rel {relative.mean():5.1f}"
                  f" | depth mean {along.mean():+5.0f} sd {along.std():3.0f} mm")
            print(f"     depth / 0.5 s {blocks(along)}")
            print(f"     abs   / 0.5 s {blocks(absolute)}")
            print(f"     rel   / 0.5 s {blocks(relative)}")
