"""Why the OpenSim walk's video case misses the relative target (issue 13 items 4 and 6):
``python results/track/video-refine/opensim_parts.py AB_DIR > OUT.txt``.

Prints, for each synthetic clip, the body parts that ``render.render_frames`` draws for the
clip's own joint names (``BodyShape(motion.names)``: a part is drawn only when its joints exist)
against the tracker's (``JOINT_NAMES``); then for the OpenSim walk's AW video MAP path
AB_DIR/opensim_walk_anthropomorphic.npz (``ab.py``'s, = video-6991a92's case) the mean
pelvis-relative error per joint (mm, ``synthetic_clips.per_joint_rel_mm``), the relative error
over the leg and hip joints only, and per 8th frame the head's offset from the pelvis (m, world x
forward along the walk, z up) of the truth and of the MAP, and its image position (px). Units: mm,
m, px. Last, the same per-joint split for the walk's and the turning walk's (first 80 frames) AW video
MAP paths, with the lumbar joint's distance from the pelvis on the MAP and on the truth (m).
"""

import sys

import numpy as np

from problems.track.body_shape import BodyShape
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import make_clip, per_joint_rel_mm

LEGS = ("l_hip", "r_hip", "l_knee", "r_knee", "l_ankle", "r_ankle", "l_heel", "r_heel", "l_mtp", "r_mtp", "l_toe",
        "r_toe")
"""Joints of the legs (the parts the OpenSim render draws besides a 15-cm torso stub)."""


def main(ab_dir: str) -> int:
    tracker = BodyShape(JOINT_NAMES)
    print(f"tracker body ({len(JOINT_NAMES)} joints): parts {', '.join(tracker.part_names)}")
    for name in ("walk", "opensim_walk", "turning_walk"):
        clip = make_clip(name)
        body = BodyShape(clip.motion.names, clip.motion.subject.height_m, clip.motion.subject.sex)
        missing = [n for n in JOINT_NAMES if n not in clip.motion.names]
        print(f"{name} render: parts {', '.join(body.part_names)}; tracker joints missing from the clip: {missing}")
    clip = make_clip("opensim_walk")
    names, truth = list(clip.motion.names), np.asarray(clip.motion.positions)
    path = np.load(f"{ab_dir}/opensim_walk_anthropomorphic.npz")["path"]
    per = per_joint_rel_mm(path, JOINT_NAMES, truth, names)
    print("opensim_walk AW video MAP, mean pelvis-relative error per joint (mm):",
          ", ".join(f"{k} {v:.0f}" for k, v in per.items()))
    print(f"  mean over all {len(per)} common joints {np.mean(list(per.values())):.1f} mm; over the legs and hips "
          f"{np.mean([per[k] for k in LEGS]):.1f} mm")
    tp, mp_pel = names.index("pelvis"), list(JOINT_NAMES).index("pelvis")
    th, mh = names.index("head"), list(JOINT_NAMES).index("head")
    cam = clip.camera
    print("frame truth_head_minus_pelvis_m map_head_minus_pelvis_m truth_head_px map_head_px")
    for k in range(0, len(path), 8):
        t, m = truth[k, th] - truth[k, tp], path[k, mh] - path[k, mp_pel]
        tu, mu = cam.project(truth[k:k + 1, th])[0], cam.project(path[k:k + 1, mh])[0]
        print(f"{k} ({t[0]:+.2f}, {t[1]:+.2f}, {t[2]:+.2f}) ({m[0]:+.2f}, {m[1]:+.2f}, {m[2]:+.2f}) "
              f"({tu[0]:.0f}, {tu[1]:.0f}) ({mu[0]:.0f}, {mu[1]:.0f})")
    for name, frames in (("walk", None), ("turning_walk", 80)):
        other = make_clip(name)
        tn, tt = list(other.motion.names), np.asarray(other.motion.positions)
        mp = np.load(f"{ab_dir}/{name}_anthropomorphic.npz")["path"][:frames]
        tt = tt[:len(mp)]
        per = per_joint_rel_mm(mp, JOINT_NAMES, tt, tn)
        lt = np.linalg.norm(tt[:, tn.index("lumbar")] - tt[:, tn.index("pelvis")], axis=1).mean()
        lm = np.linalg.norm(mp[:, list(JOINT_NAMES).index("lumbar")] - mp[:, mp_pel], axis=1).mean()
        print(f"{name} AW video MAP{'' if frames is None else f' (first {frames} frames)'}, mean pelvis-relative error "
              f"per joint (mm): " + ", ".join(f"{k} {v:.0f}" for k, v in per.items()))
        print(f"  mean {np.mean(list(per.values())):.1f} mm; lumbar {1000 * lm:.0f} mm from the pelvis on the MAP, "
              f"{1000 * lt:.0f} on the truth")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1]))
