"""python results/track/aa9b721/diagnosis/support.py: which foot is the only stance foot (``map_refine.single_support``:
L, R, or . for none / both) on frames 25-64 of the occluded walk (box over the legs on frames 30-44), for the truth
and each seed's kept filter MAP path and refined track (results/track/aa9b721, seedS), with the first frame after 30
on which the right foot is the single stance foot (the truth's left toe-off; a walker's heel strike, its double
support being instantaneous), and each path's left knee flexion (deg) on frames 35-41."""
from pathlib import Path

import numpy as np

from problems.track.map_refine import single_support
from problems.track.priors.body_pose import JOINT_NAMES as J
from problems.track.synthetic_clips import make_clip

ROOT = Path(__file__).resolve().parents[1]
FIRST, LAST = 25, 65


def flexion(X: np.ndarray, side: str) -> np.ndarray:
    h, k, a = (X[:, J.index(f"{side}_{j}")] for j in ("hip", "knee", "ankle"))
    u, v = h - k, a - k
    cos = np.sum(u * v, -1) / np.linalg.norm(u, axis=-1) / np.linalg.norm(v, axis=-1)
    return 180 - np.degrees(np.arccos(np.clip(cos, -1, 1)))


def line(name: str, X: np.ndarray) -> str:
    s = single_support(X, 30.0)
    marks = "".join("L" if a else ("R" if b else ".") for a, b in s[FIRST:LAST])
    right = 30 + int(np.argmax(s[30:, 1]))
    knee = " ".join(f"{v:3.0f}" for v in flexion(X, "l")[35:42])
    return f"{name:34s} {marks}  right from {right}  l_knee 35-41: {knee}"


walk = make_clip("walk", occlude=True)
truth = np.asarray(walk.motion.positions)[:, [list(walk.motion.names).index(n) for n in J]]
print(f"{'':34s} {''.join(str(f % 10) for f in range(FIRST, LAST))}")
print(line("truth", truth))
for seed in range(4):
    where = ROOT / f"seed{seed}" if seed else ROOT
    for prior in ("anthropomorphic", "kinematic"):
        with np.load(where / "paths" / f"walk_occluded_keypoints_{prior}_300_s{seed}.npz") as d:
            for key in ("filter_joints", "joints"):
                print(line(f"seed {seed} {prior[:4]} {'filter' if key == 'filter_joints' else 'track'}", d[key]))
