"""Where an AW video MAP path of the turning walk leaves the person (issue 13 item 6), no solve:
``PYTHONPATH=. python results/track/kp-turn/why_lost.py PATH.npz [CLIP] > OUT.txt``.

PATH.npz: a filter MAP path (T, 18, 3) m, world frame (key ``path``: ``results/track/video-refine/ab.py``;
or ``joints``: ``evaluation.run_case(keep_dir=...)``, as ``results/track/kp-turn/ab.py`` keeps them);
CLIP (default turning_walk) its truth (``make_clip``). Prints per 10th frame: the hips' yaw (deg, + = ccw
= left, towards the camera) of the truth and the MAP; the pelvis's error in the camera frame (mm: x image
right, y image down, z depth along the optical axis, + = farther); the lowest foot joint's image row error
(px, + = lower in the image); the pelvis's image error (px); the pelvis's ground speed over the next 10
frames (m/s) and its direction of travel (deg) for the MAP and the truth; the lowest sole joint's height
(cm). Then the truth's lowest sole point's range over the clip (cm) and the frames on which the MAP's
lowest sole point is under -2 / -5 cm.
"""

import sys

import numpy as np

from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import make_clip

FEET = ("ankle", "heel", "mtp", "toe")
SOLES = ("heel", "mtp", "toe")


def hip_yaw(x: np.ndarray, names: list[str]) -> np.ndarray:
    """(T,) deg: the direction the hips face (the hip line's left normal), unwrapped."""
    d = x[:, names.index("l_hip")] - x[:, names.index("r_hip")]
    return np.degrees(np.unwrap(np.arctan2(d[:, 1], d[:, 0]) - np.pi / 2))


def main(path_file: str, clip_name: str = "turning_walk") -> int:
    clip = make_clip(clip_name)
    names, ours = list(clip.motion.names), list(JOINT_NAMES)
    data = np.load(path_file)
    J = data["path"] if "path" in data.files else data["joints"]
    T = np.asarray(clip.motion.positions)[:len(J)]
    cam = clip.camera
    feet = [i for i, n in enumerate(ours) if n[2:] in FEET]
    feet_t = [names.index(ours[i]) for i in feet]
    soles = [i for i, n in enumerate(ours) if n[2:] in SOLES]
    pm, pt = J[:, ours.index("pelvis")], T[:, names.index("pelvis")]
    err = (pm - pt) @ cam.R.T
    row = cam.project(J[:, feet])[..., 1].max(axis=1) - cam.project(T[:, feet_t])[..., 1].max(axis=1)
    img = cam.project(pm[:, None])[:, 0] - cam.project(pt[:, None])[:, 0]
    ym, yt = hip_yaw(J, ours), hip_yaw(T, names)
    low = J[:, soles, 2].min(axis=1)
    print(f"# {path_file} against {clip_name}'s truth ({len(J)} frames)")
    print("frame yaw_truth yaw_map yaw_err | pel_x pel_y pel_depth mm | foot_row_px | pel_img_px x y | "
          "speed map truth m/s | travel map truth deg | map_sole_cm")
    for k in range(0, len(J), 10):
        k2 = min(k + 10, len(J) - 1)
        s = max(k2 - k, 1) / clip.motion.fps
        dm, dt = pm[k2, :2] - pm[k, :2], pt[k2, :2] - pt[k, :2]
        print(f"{k:5d} {yt[k]:9.1f} {ym[k]:7.1f} {ym[k] - yt[k]:7.1f} | {err[k, 0] * 1e3:5.0f} {err[k, 1] * 1e3:5.0f} "
              f"{err[k, 2] * 1e3:9.0f} | {row[k]:11.1f} | {img[k, 0]:6.1f} {img[k, 1]:5.1f} | "
              f"{np.linalg.norm(dm) / s:9.2f} {np.linalg.norm(dt) / s:5.2f} | {np.degrees(np.arctan2(dm[1], dm[0])):10.1f} "
              f"{np.degrees(np.arctan2(dt[1], dt[0])):5.1f} | {low[k] * 100:+6.1f}")
    truth_low = T[:, [names.index(ours[i]) for i in soles], 2].min(axis=1)
    print(f"truth's lowest sole point over the clip: {truth_low.min() * 100:+.1f}..{truth_low.max() * 100:+.1f} cm")
    for n in (90, len(J)):
        print(f"first {n} frames: lowest sole point under -2 cm on {int(np.sum(low[:n] < -0.02))}, under -5 cm on "
              f"{int(np.sum(low[:n] < -0.05))}; MAP yaw range {ym[:n].min():+.1f}..{ym[:n].max():+.1f} deg, truth "
              f"{yt[:n].min():+.1f}..{yt[:n].max():+.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:]))
