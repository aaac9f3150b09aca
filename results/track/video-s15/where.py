"""Where the AW walk's video error sits (issue 13 item 6), from the saved MAP path, no solve:
``PYTHONPATH=. python results/track/video-s15/where.py results/track/video-refine/ab1 > OUT.txt``, or for
another saved track ``PYTHONPATH=. python results/track/video-s15/where.py PATHS.npz CLIP``
(``evaluation.write_paths``'s file; CLIP walk, opensim_walk or turning_walk).

Reads AB_DIR/walk_anthropomorphic.npz (``video-refine/ab.py``'s filter MAP path, (191, 18, 3) m,
world frame; its errors are the committed case's 274.66 / 71.14 mm, checked below) and the walk's
truth (``make_clip``), and prints (mm unless named):

1. per joint: pelvis-relative error (the mean over frames of ``synthetic_clips.per_joint_rel_mm``),
   its split into the camera frame's axes (RMS over frames of the relative offset's error along x =
   image right / lateral, y = image down / vertical, z = depth along the optical axis), and the part
   of it that is a constant offset in the walker's heading frame (the joint's mean error vector in
   the truth pelvis's heading frame: forward, left, up; ``bias``) against what is left when that
   constant is removed (``varying``);
2. the mean relative error over joints with each joint's constant heading-frame offset removed
   (what a perfect per-joint calibration would give), with the depth component of every error
   dropped (what the image plane sees), and with the depth component only;
3. per 10 frames: absolute and relative error, the pelvis's camera-frame error (x, y, z);
4. the absolute error's split: the mean over frames of |pelvis error| and of the relative error,
   and the absolute error with the pelvis's depth error removed (each frame's joints shifted along
   the optical axis by the pelvis's depth error);
5. the heading: per 10 frames the MAP's hip-line yaw minus the truth's (deg, + = ccw, i.e. towards
   the camera, which looks along -y from y = +7.8 m), and the relative error with the MAP's
   pelvis-relative pose turned about the vertical by a constant angle, and by each frame's best
   angle (0.5-deg grid over +-40 deg).
"""

import sys
from pathlib import Path

import numpy as np

from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import joint_errors, make_clip, per_joint_rel_mm


def heading_frames(truth: np.ndarray, names: list[str]) -> np.ndarray:
    """Per-frame rotation (T, 3, 3), rows forward / left / up, of the truth's hips (world z up)."""
    lh, rh = truth[:, names.index("l_hip")], truth[:, names.index("r_hip")]
    left = lh - rh
    left[:, 2] = 0.0
    left /= np.linalg.norm(left, axis=1, keepdims=True)
    up = np.broadcast_to([0.0, 0.0, 1.0], left.shape)
    forward = np.cross(left, up)
    return np.stack([forward, left, up], axis=1)


def main(source: str, clip_name: str = "walk") -> int:
    """Print the breakdown (module docstring) for the saved MAP path ``SOURCE/walk_anthropomorphic.npz``
    (``source`` a folder) or for an ``evaluation.write_paths`` file (``source`` a .npz: its track
    ``joints``) of the clip ``clip_name``."""
    clip = make_clip(clip_name)
    names = list(clip.motion.names)
    if source.endswith(".npz"):
        path, note = np.load(source)["joints"], ""
    else:
        path, note = np.load(f"{source}/walk_anthropomorphic.npz")["path"], " (the committed case: 274.66 / 71.14)"
    truth = np.asarray(clip.motion.positions)[:len(path)]
    absolute, relative, common = joint_errors(path, JOINT_NAMES, truth, names)
    print(f"{clip_name} AW video MAP ({len(path)} frames, {len(common)} common joints): abs {absolute.mean():.2f} / "
          f"rel {relative.mean():.2f} mm{note}")
    a = path[:, [list(JOINT_NAMES).index(n) for n in common]]
    b = truth[:, [names.index(n) for n in common]]
    p = common.index("pelvis")
    err = (a - a[:, p:p + 1]) - (b - b[:, p:p + 1])  # (T, J, 3) m, world frame, relative offsets
    R = clip.camera.R
    err_cam = err @ R.T
    H = heading_frames(truth, names)
    err_head = np.einsum("tij,tkj->tki", H, err)  # forward, left, up
    bias = err_head.mean(axis=0)  # (J, 3)
    varying = err_head - bias
    per = per_joint_rel_mm(path, JOINT_NAMES, truth, names)
    print("\n1. joint: rel | RMS camera x (lateral) / y (vertical) / z (depth) | heading-frame bias "
          "(forward, left, up) | |bias| | rel with bias removed")
    for j, n in enumerate(common):
        if n == "pelvis":
            continue
        rms = 1000 * np.sqrt(np.mean(err_cam[:, j] ** 2, axis=0))
        bj = 1000 * bias[j]
        vj = 1000 * np.linalg.norm(varying[:, j], axis=1).mean()
        print(f"{n:11s} {per[n]:6.1f} | {rms[0]:5.1f} / {rms[1]:5.1f} / {rms[2]:5.1f} | "
              f"({bj[0]:+6.1f}, {bj[1]:+6.1f}, {bj[2]:+6.1f}) | {np.linalg.norm(bj):5.1f} | {vj:6.1f}")
    J = len(common)
    no_bias = 1000 * np.linalg.norm(varying, axis=-1).sum(axis=1).mean() / J
    plane = 1000 * np.linalg.norm(err_cam[..., :2], axis=-1).sum(axis=1).mean() / J
    depth = 1000 * np.abs(err_cam[..., 2]).sum(axis=1).mean() / J
    print(f"\n2. mean rel over the {J} joints (pelvis counted as 0, as joint_errors): {relative.mean():.2f}; each "
          f"joint's constant heading-frame offset removed {no_bias:.2f}; image-plane part only (x, y) {plane:.2f}; "
          f"depth part only |z| {depth:.2f}")
    for group, members in (("feet (ankle, heel, mtp, toe)", ("ankle", "heel", "mtp", "toe")), ("knees", ("knee",)),
                           ("hips", ("hip",)), ("upper body", ("lumbar", "neck", "head", "shoulder"))):
        idx = [j for j, n in enumerate(common) if n.split("_")[-1] in members]
        share = 1000 * np.linalg.norm(err[:, idx], axis=-1).sum(axis=1).mean() / J
        print(f"   {group}: {len(idx)} joints carry {share:.2f} mm of the {relative.mean():.2f}")
    pel_cam = 1000 * ((a[:, p] - b[:, p]) @ R.T)
    print("\n3. frames | abs | rel | pelvis camera-frame error x / y / z (depth, + = farther)")
    for k in range(0, len(path), 10):
        s = slice(k, min(k + 10, len(path)))
        e = pel_cam[s].mean(axis=0)
        print(f"{k:3d}-{s.stop - 1:3d} | {absolute[s].mean():6.1f} | {relative[s].mean():5.1f} | "
              f"{e[0]:+6.1f} / {e[1]:+6.1f} / {e[2]:+7.1f}")
    shift = (a[:, p] - b[:, p]) @ R.T
    shift[:, :2] = 0.0
    a_shift = a - (shift @ R)[:, None, :]
    abs_nodepth = 1000 * np.linalg.norm(a_shift - b, axis=-1).mean(axis=1)
    print(f"\n4. |pelvis error| {np.linalg.norm(pel_cam, axis=1).mean():.1f} (x {np.abs(pel_cam[:, 0]).mean():.1f}, "
          f"y {np.abs(pel_cam[:, 1]).mean():.1f}, z {np.abs(pel_cam[:, 2]).mean():.1f}); abs {absolute.mean():.1f}; "
          f"abs with the pelvis's depth error removed {abs_nodepth.mean():.1f}")
    hip_l, hip_r = common.index("l_hip"), common.index("r_hip")

    def hip_yaw(x: np.ndarray) -> np.ndarray:
        d = x[:, hip_l] - x[:, hip_r]
        return np.degrees(np.arctan2(d[:, 1], d[:, 0]))

    dyaw = (hip_yaw(a) - hip_yaw(b) + 180.0) % 360.0 - 180.0
    print("\n5. hip yaw error (deg) per 10 frames: " + ", ".join(f"{dyaw[k:k + 10].mean():+.1f}"
                                                          for k in range(0, len(dyaw), 10))
          + f"; mean {dyaw.mean():+.1f}, positive on {int((dyaw > 0).sum())} of {len(dyaw)} frames")
    ra, rb = a - a[:, p:p + 1], b - b[:, p:p + 1]

    def turned(deg: np.ndarray) -> np.ndarray:
        c, s_ = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        x, y = ra[..., 0], ra[..., 1]
        return np.stack([c * x - s_ * y, s_ * x + c * y, ra[..., 2]], axis=-1)

    def rel_of(x: np.ndarray) -> np.ndarray:
        return 1000 * np.linalg.norm(x - rb, axis=-1).mean(axis=-1)

    consts = ", ".join(f"{d:+d} deg {rel_of(turned(np.full((len(a), 1), float(d)))).mean():.2f}"
                       for d in (-20, -15, -10, -5, 0))
    grid = np.arange(-40.0, 40.01, 0.5)
    per_frame = np.stack([rel_of(turned(np.full((len(a), 1), g))) for g in grid])  # (G, T)
    print(f"   rel with the relative pose turned by a constant: {consts}; by each frame's best angle "
          f"{per_frame.min(axis=0).mean():.2f} (best angle mean {grid[per_frame.argmin(axis=0)].mean():+.1f} deg)")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    if not ((len(args) == 1 and Path(args[0], "walk_anthropomorphic.npz").is_file())
            or (len(args) == 2 and args[0].endswith(".npz") and Path(args[0]).is_file()
                and args[1] in ("walk", "opensim_walk", "turning_walk"))):
        print("usage: python results/track/video-s15/where.py AB_DIR (holding walk_anthropomorphic.npz) | "
              "PATHS.npz CLIP", file=sys.stderr)
        raise SystemExit(2)
    raise SystemExit(main(*args))
