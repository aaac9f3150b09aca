"""Where the turning walk's AW video track goes wrong (issue 13 item 6), from the saved filter MAP
path (no filter run): ``python results/track/video-refine/turning_loss.py AB_DIR [CLIP] > OUT.txt``.

AB_DIR/CLIP_anthropomorphic.npz is ``ab.py``'s MAP path (T, J, 3) m (``ab1/``: it reproduces
video-6991a92's AW cases). Printed per 5th frame: the mean abs / pelvis-relative joint error (mm),
the MAP pelvis's error in the camera frame (mm: ``right`` along image x, ``down`` along image y,
``depth`` along the optical axis), its ground distance from the truth's pelvis (mm), the heading
(hip axis, ``heading_check.hip_heading``) of the truth and of the MAP and the MAP's error (deg,
ccw), the MAP pelvis's height (m), and the image position error of the pelvis (px); then per
MAP heel strike (``heading_refine.strike_events``) ``heading_check.step_split`` (step length, direction error, depth error and its
part from the direction); first a summary over all frames (the heading range to ``LOST``, the
pelvis image error to ``EARLY``). Units: mm, deg, m, px.
"""

import sys

import numpy as np

from problems.track.heading_check import heel_strikes, hip_heading, step_split, wrapped_deg
from problems.track.heading_refine import strike_events
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import joint_errors, make_clip

LOST = 150
"""Last frame before every walker of the turning AW case has fallen (151)."""
EARLY = 80
"""Last frame of the early window (the MAP path sinks from 84)."""


def main(ab_dir: str, clip_name: str = "turning_walk") -> int:
    clip = make_clip(clip_name)
    path = np.load(f"{ab_dir}/{clip_name}_anthropomorphic.npz")["path"]
    names = list(JOINT_NAMES)
    tnames = list(clip.motion.names)
    truth_all = np.asarray(clip.motion.positions)
    truth = truth_all[:, [tnames.index(n) for n in names]]
    a, r, _ = joint_errors(path, names, truth_all, tnames)
    cam = clip.camera
    pel = names.index("pelvis")
    err_cam = (path[:, pel] - truth[:, pel]) @ cam.R.T * 1000.0
    ground = np.linalg.norm((path[:, pel] - truth[:, pel])[:, :2], axis=1) * 1000.0
    h_t, h_m = wrapped_deg(hip_heading(truth, names)), wrapped_deg(hip_heading(path, names))
    h_e = wrapped_deg(np.radians(h_m - h_t))
    px = np.linalg.norm(cam.project(path[:, pel]) - cam.project(truth[:, pel]), axis=-1)
    print(f"# {clip_name}: AW filter MAP path {ab_dir}; mean abs / rel {a.mean():.1f} / {r.mean():.1f} mm")
    print(f"# over all frames 0-{LOST}: MAP heading {h_m[:LOST + 1].min():.1f}..{h_m[:LOST + 1].max():.1f} deg, truth "
          f"{h_t[0]:.1f} -> {h_t[LOST]:.1f}; over 0-{EARLY}: pelvis image error <= {px[:EARLY + 1].max():.1f} px "
          f"(mean {px[:EARLY + 1].mean():.1f}), depth error {err_cam[20, 2]:.0f} mm at 20, {err_cam[EARLY, 2]:.0f} at {EARLY}")
    print("frame abs_mm rel_mm pel_right_mm pel_down_mm pel_depth_mm pel_ground_mm truth_head_deg map_head_deg "
          "head_err_deg map_pel_z_m pel_img_px")
    for k in range(0, len(path), 5):
        print(f"{k} {a[k]:.0f} {r[k]:.0f} {err_cam[k, 0]:.0f} {err_cam[k, 1]:.0f} {err_cam[k, 2]:.0f} {ground[k]:.0f} "
              f"{h_t[k]:.1f} {h_m[k]:.1f} {h_e[k]:.1f} {path[k, pel, 2]:.3f} {px[k]:.1f}")
    events = strike_events(path, names)[1:]  # the lower-heel rule (the fallen heels lie at -0.3 m)
    strikes = {}
    for foot in ("l_heel", "r_heel"):
        strikes[f"map_{foot}"] = [k for k, heel in events if heel == foot]
        strikes[f"truth_{foot}"] = heel_strikes(truth[:, names.index(foot), 2])
    print("# heel strikes:", strikes)
    print("# per MAP strike (heading_check.step_split)")
    for row in step_split(path, truth, names, cam.R, strikes):
        print(" ".join(f"{k}={v:.1f}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:]))
