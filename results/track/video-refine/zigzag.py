"""Per strike of a refined video path: turn, depth shift and what they did (issue 13 item 6):
``python results/track/video-refine/zigzag.py AB_DIR REFINED_DIR RERUN_JSONL [CLIP ...]``.

AB_DIR/CLIP_anthropomorphic.npz is ``ab.py``'s filter MAP path, REFINED_DIR/CLIP_anthropomorphic_vI.npz
``rerun.py --save``'s refined path of the I-th variant line of CLIP in RERUN_JSONL (rerun.py's output).
Printed per variant and strike: the frame, heel, turn (deg, ccw) and depth shift (m, away from the
camera positive) chosen there, and at the strike's frame the pelvis's depth error (mm, along the
camera's horizontal optical axis; + = farther than the truth) and hip-axis heading error (deg,
``heading_check.hip_heading``) of the filter path and of the refined path; the summed turn so far
(deg); and per variant the mean abs / rel joint errors over the first ``FIRST`` frames (the turning
walk's AW MAP path sinks from 84 and falls) for the filter path and the refined one. Units: mm, m, deg.
"""

import json
import sys

import numpy as np

from problems.track.heading_check import hip_heading, wrapped_deg
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import joint_errors, make_clip

FIRST = 80
"""Frames of the early-window means (before the turning walk's MAP path sinks, frame 84)."""


def errors(path, truth, names, axis):
    """(T,) pelvis depth error (mm) and (T,) heading error (deg) of a path against the truth."""
    pel = names.index("pelvis")
    depth = 1000.0 * (path[:, pel] - truth[:, pel]) @ axis
    head = wrapped_deg(hip_heading(path, names) - hip_heading(truth, names))
    return depth, head


def main(ab_dir, refined_dir, jsonl, clips):
    lines = [json.loads(s) for s in open(jsonl) if s.startswith("{")]
    for clip_name in clips or sorted({d["clip"] for d in lines}):
        clip = make_clip(clip_name)
        tnames = list(clip.motion.names)
        names = [n for n in JOINT_NAMES if n in tnames]
        truth = np.asarray(clip.motion.positions)[:, [tnames.index(n) for n in names]]
        keep = [list(JOINT_NAMES).index(n) for n in names]
        axis = clip.camera.R[2] * [1.0, 1.0, 0.0]
        axis /= np.linalg.norm(axis)
        full = np.load(f"{ab_dir}/{clip_name}_anthropomorphic.npz")["path"]
        truth_all = np.asarray(clip.motion.positions)
        a0, r0, _ = joint_errors(full, JOINT_NAMES, truth_all, tnames)
        base = full[:, keep]
        d0, h0 = errors(base, truth, names, axis)
        variants = [d for d in lines if d["clip"] == clip_name and d["variant"] != "filter"]
        for index, d in enumerate(variants):
            refined = np.load(f"{refined_dir}/{clip_name}_anthropomorphic_v{index}.npz")["path"]
            a1, r1, _ = joint_errors(refined, JOINT_NAMES, truth_all, tnames)
            path = refined[:, keep]
            d1, h1 = errors(path, truth, names, axis)
            option = {k: v for k, v in d["variant"].items() if k != "image"}
            print(f"# {clip_name} v{index} {option} image {d['variant'].get('image')}: abs / rel "
                  f"{d['abs_mm']:.1f} / {d['rel_mm']:.1f} mm; first {FIRST} frames filter {a0[:FIRST].mean():.1f} / "
                  f"{r0[:FIRST].mean():.1f}, refined {a1[:FIRST].mean():.1f} / {r1[:FIRST].mean():.1f} mm")
            print("frame heel turn_deg shift_m filter_depth_mm filter_head_deg refined_depth_mm refined_head_deg "
                  "summed_turn_deg")
            summed = 0.0
            for k, heel, turn, shift in zip(d["frames"], d["heels"], d["turns_deg"], d["shifts_m"]):
                summed += turn
                print(f"{k} {heel} {turn:+.1f} {shift:+.2f} {d0[k]:.0f} {h0[k]:+.1f} {d1[k]:.0f} {h1[k]:+.1f} "
                      f"{summed:+.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]))
