"""The feet of a video track against the truth (issue 13 item 6, the OpenSim AW case), from saved paths,
no solve: ``PYTHONPATH=. python results/track/video-opensim/feet.py PATHS.npz [PATHS.npz ...] CLIP``.

PATHS.npz: ``evaluation.write_paths``'s file (its track ``joints``, or ``video-refine/ab.py``'s ``path``;
(T, 18, 3) m, world frame, z up) of
the clip CLIP (walk, opensim_walk, turning_walk; its truth from ``make_clip``). Per file and foot:

1. the stance frames (the heel within 10 cm of its lowest height over the clip and moving < 0.3 m/s
   horizontally: a planted heel that rolls up keeps its place; a stance is a run of such frames) of the
   truth and of the track, with each stance's mean heel place along the walking direction (world x, m);
2. the feet's pelvis-relative error (ankle, heel, mtp, toe, mm) over the truth's stance frames and over
   its swing frames, and the error of the heel's height (track minus truth, mm) in the truth's stance.
"""

import sys

import numpy as np

from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import make_clip

FEET = ("ankle", "heel", "mtp", "toe")


def stances(heel: np.ndarray, fps: float) -> list[tuple[int, int]]:
    """(first, last) frames of each run of frames with the heel (T, 3) m low and still (module doc)."""
    speed = np.zeros(len(heel))
    speed[1:-1] = np.linalg.norm(heel[2:, :2] - heel[:-2, :2], axis=1) * fps / 2
    speed[0], speed[-1] = speed[1], speed[-2]
    on = (heel[:, 2] < heel[:, 2].min() + 0.10) & (speed < 0.3)
    runs, start = [], None
    for k, flag in enumerate(np.append(on, False)):
        if flag and start is None:
            start = k
        elif not flag and start is not None:
            runs.append((start, k - 1))
            start = None
    return runs


def report(npz: str, clip_name: str) -> None:
    clip = make_clip(clip_name)
    names, fps = list(clip.motion.names), clip.motion.fps
    saved = np.load(npz)
    track = saved["joints"] if "joints" in saved else saved["path"]
    truth = np.asarray(clip.motion.positions)[:len(track)]
    print(f"{npz} ({clip_name}, {len(track)} frames at {fps:g} Hz)")
    for side in ("l", "r"):
        ht, hm = truth[:, names.index(f"{side}_heel")], track[:, JOINT_NAMES.index(f"{side}_heel")]
        st, sm = stances(ht, fps), stances(hm, fps)
        fmt = lambda runs, h: ", ".join(f"{a}-{b} (x {h[a:b + 1, 0].mean():.2f})" for a, b in runs)  # noqa: E731
        print(f"  {side} foot stances: truth {fmt(st, ht)}; track {fmt(sm, hm)}")
        on = np.zeros(len(track), bool)
        for a, b in st:
            on[a:b + 1] = True
        pt, pm = truth[:, names.index("pelvis")], track[:, JOINT_NAMES.index("pelvis")]
        err = np.stack([np.linalg.norm((track[:, JOINT_NAMES.index(f"{side}_{j}")] - pm)
                                       - (truth[:, names.index(f"{side}_{j}")] - pt), axis=1) for j in FEET], 1)
        dz = 1000 * (hm[:, 2] - ht[:, 2])
        print(f"    rel error (mm) {', '.join(FEET)}: stance {np.round(1000 * err[on].mean(0)).astype(int).tolist()}"
              f", swing {np.round(1000 * err[~on].mean(0)).astype(int).tolist()}; heel height error in stance "
              f"{dz[on].mean():+.0f} mm (truth heel {1000 * ht[on, 2].mean():.0f} mm up)")


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) < 2 or not all(a.endswith(".npz") for a in args[:-1]) or args[-1] not in (
            "walk", "opensim_walk", "turning_walk"):
        print("usage: python results/track/video-opensim/feet.py PATHS.npz [PATHS.npz ...] CLIP", file=sys.stderr)
        raise SystemExit(2)
    for path in args[:-1]:
        report(path, args[-1])
