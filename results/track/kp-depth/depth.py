"""Where the absolute error of a tracked path sits: the pelvis error split into depth (along
the camera's horizontal ray to the true pelvis), lateral (across it, horizontal) and vertical
(mm), the body's heading bias (deg, hips' normal against the truth's) and the absolute error
with the pelvis depth error removed (every joint moved along the ray by it), for the committed
keypoint paths (filter's MAP and refined) and the video walk's MAP path (no solve); then the
segment lengths (m) of the truth (median over frames), of the tracker's default body at the true
stature (``BodyDimensions.for_leg_length(0.53 h)``, the video cases' body) and of the keypoint
cases' fitted body (``body_fit.keypoint_body``, the committed cases' ``body``).

    python results/track/kp-depth/depth.py > results/track/kp-depth/depth.txt

Reads results/track/ba52bbb/paths/*.npz (keypoints, 300 particles, seed 0) and
results/track/video-refine/ab1/walk_anthropomorphic.npz (the video AW walk's MAP path at 6991a92,
= results/track/video-86d180e's walk case, 274.7 / 71.1 mm). Truth and camera:
``synthetic_clips.make_clip``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from problems.track.pose_fit3d import N_PARAMS, joints_of
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions
from problems.track.synthetic_clips import joint_errors, make_clip

ROOT = Path(__file__).resolve().parents[1]


def split(est: np.ndarray, names, clip) -> dict:
    """Pelvis error components (mm, mean signed and mean |.|), heading bias (deg) and errors."""
    truth = np.asarray(clip.motion.positions)[:len(est)]
    tn = clip.motion.names
    p_est, p_true = est[:, list(names).index("pelvis")], truth[:, tn.index("pelvis")]
    ray = p_true - clip.camera.center
    ray[:, 2] = 0.0
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    side = np.stack([-ray[:, 1], ray[:, 0], np.zeros(len(ray))], axis=1)
    e = (p_est - p_true) * 1000  # mm
    depth, lateral, vertical = (np.einsum("tc,tc->t", e, ray), np.einsum("tc,tc->t", e, side), e[:, 2])

    def heading(X, nm):
        hips = X[:, list(nm).index("l_hip")] - X[:, list(nm).index("r_hip")]
        return np.arctan2(-hips[:, 0], hips[:, 1])  # forward = hips' left-to-right normal, horizontal

    bias = np.degrees(np.angle(np.exp(1j * (heading(est, names) - heading(truth, tn)))))
    absolute, relative, _ = joint_errors(est, names, truth, tn)
    shifted = est - depth[:, None, None] / 1000 * ray[:, None, :]
    abs_nodepth, _, _ = joint_errors(shifted, names, truth, tn)
    dist_true = np.linalg.norm((p_true - clip.camera.center)[:, :2], axis=1)
    thirds = np.array_split(np.arange(len(est)), 3)
    return dict(abs=absolute.mean(), rel=relative.mean(), abs_nodepth=abs_nodepth.mean(),
                depth=depth.mean(), depth_abs=np.abs(depth).mean(), lateral=lateral.mean(),
                lateral_abs=np.abs(lateral).mean(), vertical=vertical.mean(),
                depth_thirds=[depth[t].mean() for t in thirds], depth_pct=0.1 * depth.mean() / dist_true.mean(),
                heading=bias.mean(), heading_sd=bias.std())


def main() -> None:
    """Print the split of every committed keypoint path and of the video walk's MAP path, then
    the segment lengths. "abs, pelvis depth removed": every joint moved by the pelvis error's
    component along the HORIZONTAL ray from the camera's centre to the true pelvis (not the
    optical axis), then the absolute error."""
    rows = []
    for clip_name in ("walk", "opensim_walk", "turning_walk"):
        clip = make_clip(clip_name)
        for prior in ("anthropomorphic", "kinematic"):
            f = np.load(ROOT / "ba52bbb" / "paths" / f"{clip_name}_keypoints_{prior}_300_s0.npz")
            names = [str(n) for n in f["names"]]
            rows.append((clip_name, "keypoints", prior, "filter MAP", split(f["filter_joints"], names, clip)))
            rows.append((clip_name, "keypoints", prior, "refined", split(f["joints"], names, clip)))
    video = np.load(ROOT / "video-refine" / "ab1" / "walk_anthropomorphic.npz")["path"]
    rows.append(("walk", "video", "anthropomorphic", "filter MAP", split(video, JOINT_NAMES, make_clip("walk"))))
    print("clip | likelihood | prior | path | abs | rel | abs, pelvis depth removed | pelvis depth mean (|.|) "
          "[thirds] | depth % of distance | lateral mean (|.|) | vertical | heading bias deg (sd)")
    for clip_name, kind, prior, path, s in rows:
        print(f"{clip_name} | {kind} | {prior} | {path} | {s['abs']:.1f} | {s['rel']:.1f} | {s['abs_nodepth']:.1f} | "
              f"{s['depth']:+.0f} ({s['depth_abs']:.0f}) [{', '.join(f'{d:+.0f}' for d in s['depth_thirds'])}] | "
              f"{s['depth_pct']:+.2f} | {s['lateral']:+.0f} ({s['lateral_abs']:.0f}) | {s['vertical']:+.0f} | "
              f"{s['heading']:+.1f} ({s['heading_sd']:.1f})")
    print()
    lengths()


def lengths() -> None:
    """Segment lengths (m): truth, default body at the true stature, keypoint-fitted body."""
    pairs = {"thigh": ("hip", "knee"), "shank": ("knee", "ankle"), "pelvis-neck": ("pelvis", "neck"),
             "neck-head": ("neck", "head"), "hip width": ("l_hip", "r_hip")}
    print("clip | body | " + " | ".join(pairs) + " | hip-ankle | pelvis height standing")
    for clip_name in ("walk", "opensim_walk"):
        clip = make_clip(clip_name)
        X, tn = np.asarray(clip.motion.positions), list(clip.motion.names)

        def seg(X, nm, a, b):
            sides = [("", "")] if a in nm or a.startswith(("l_", "r_")) else [("l_", "l_"), ("r_", "r_")]
            vals = [np.nanmedian(np.linalg.norm(X[:, nm.index(p + a)] - X[:, nm.index(q + b)], axis=1))
                    for p, q in sides if p + a in nm and q + b in nm]
            return float(np.mean(vals)) if vals else float("nan")

        case = ROOT / "ba52bbb" / "cases" / f"{clip_name}_keypoints_anthropomorphic.json"
        bodies = {"truth": None,
                  "default (true stature)": BodyDimensions.for_leg_length(0.53 * clip.motion.subject.height_m),
                  "keypoint-fitted": BodyDimensions(**json.loads(case.read_text())["body"])}
        for label, dims in bodies.items():
            if dims is None:
                vals, pelvis = [seg(X, tn, *ab) for ab in pairs.values()], np.nanmedian(X[:, tn.index("pelvis"), 2])
            else:
                J = joints_of(np.zeros((1, N_PARAMS)), dims)[0]
                vals = [seg(J[None], list(JOINT_NAMES), *ab) for ab in pairs.values()]
                pelvis = J[0, 2] - J[:, 2].min()
            print(f"{clip_name} | {label} | " + " | ".join(f"{v:.3f}" for v in vals) + f" | {vals[0] + vals[1]:.3f} | "
                  f"{pelvis:.3f}{' (walking median)' if dims is None else ''}")


if __name__ == "__main__":
    main()
