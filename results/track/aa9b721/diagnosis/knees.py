"""python results/track/aa9b721/diagnosis/knees.py: the largest knee flexion (deg, 0 = straight) of each kept
path of results/track/aa9b721 (filter's MAP and refined track), over the clip and over the occlusion box
(frames 30-45 of the occluded walk), against the truth's; and seed 2's AW left leg frame by frame under the box."""
from pathlib import Path

import numpy as np

from problems.track.priors.body_pose import JOINT_NAMES as J
from problems.track.synthetic_clips import make_clip

ROOT = Path(__file__).resolve().parents[1]


def flexion(X: np.ndarray, side: str) -> np.ndarray:
    h, k, a = (X[:, J.index(f"{side}_{j}")] for j in ("hip", "knee", "ankle"))
    u, v = h - k, a - k
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    return 180 - np.degrees(np.arccos(np.clip(cos, -1, 1)))


walk = make_clip("walk", occlude=True)
truth = np.asarray(walk.motion.positions)[:, [list(walk.motion.names).index(n) for n in J]]
print(f"truth (walk): max knee flexion {max(flexion(truth, 'l').max(), flexion(truth, 'r').max()):.0f} deg")
for f in sorted(ROOT.glob("**/paths/*.npz")):
    with np.load(f) as d:
        for key in ("filter_joints", "joints"):
            m = np.maximum(flexion(d[key], "l"), flexion(d[key], "r"))
            print(f"{str(f.relative_to(ROOT)):70s} {'filter' if key == 'filter_joints' else 'track '}: max {m.max():3.0f} deg"
                  f" (frame {m.argmax()}), frames 30-45 {m[30:46].max():3.0f}")
with np.load(ROOT / "seed2" / "paths" / "walk_occluded_keypoints_anthropomorphic_300_s2.npz") as d:
    X = d["filter_joints"]
print("seed 2 AW filter MAP, left leg: frame, knee flexion truth / MAP (deg), ankle height truth / MAP (m), ankle error (mm)")
for k in range(30, 47):
    print(f"  {k}: {flexion(truth, 'l')[k]:4.0f} / {flexion(X, 'l')[k]:4.0f}   {truth[k, 10, 2]:.2f} / {X[k, 10, 2]:.2f}"
          f"   {1000 * np.linalg.norm((X[k, 10] - X[k, 0]) - (truth[k, 10] - truth[k, 0])):4.0f}")
