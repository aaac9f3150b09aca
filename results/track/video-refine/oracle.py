"""What per-strike refinement could give at best (issue 13 item 6): ``python
results/track/video-refine/oracle.py AB_DIR [CLIP ...] > OUT.txt``, on ``ab.py``'s saved filter
MAP paths AB_DIR/CLIP_anthropomorphic.npz (no filter, no image).

The moves of ``heading_refine.refine_headings`` (at each MAP strike of ``strike_events``, in frame
order: a shift of the rest of the path along the horizontal ray from the camera to the stance heel,
ramped in over ``SHIFT_RAMP`` frames, then a turn of the rest about that heel), but with the amounts
taken from the truth instead of a lattice search on the image: the shift puts the stance heel at the
truth's same heel's depth along the ray on that frame; the turn points the pivot-to-next-strike
heel direction at the truth's (the same heel at the next strike's frame). Printed per clip, abs /
rel mean joint errors (mm) of the filter path, the oracle shifts only, and the oracle shifts + turns,
over all frames and over the first ``FIRST`` (before the turning MAP path sinks). Units: mm, m, rad.
"""

import sys

import numpy as np

from problems.track.heading_refine import SHIFT_RAMP, strike_events, turned
from problems.track.priors.body_pose import JOINT_NAMES
from problems.track.synthetic_clips import joint_errors, make_clip

FIRST = 80
"""Frames of the early-window means."""


def oracle(path: np.ndarray, truth: np.ndarray, center: np.ndarray, turns: bool) -> np.ndarray:
    """The module doc's oracle refinement of ``path`` (T, J, 3) m against ``truth`` (T, J, 3) m
    (the tracker's joint names), camera centre ``center`` (3,) m."""
    names = list(JOINT_NAMES)
    path = path.copy()
    events = strike_events(path, names)
    for n, (start, heel) in enumerate(events):
        j = names.index(heel)
        ray = (path[start, j] - center) * [1.0, 1.0, 0.0]
        ray /= np.linalg.norm(ray)
        shift = float((truth[start, j] - path[start, j]) @ ray)
        first = max(0, start - SHIFT_RAMP) if start > 0 else 0
        ramp = np.clip((np.arange(first, len(path)) - first + 1) / (start - first + 1), 0.0, 1.0)
        path[first:] += shift * ramp[:, None, None] * ray
        if turns and n + 1 < len(events):
            k, nxt = events[n + 1][0], names.index(events[n + 1][1])
            pivot = path[start, j] * [1.0, 1.0, 0.0]
            a, b = path[k, nxt] - pivot, truth[k, nxt] - pivot
            angle = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
            angle = (angle + np.pi) % (2 * np.pi) - np.pi
            path[start:] = turned(path[start:], pivot, np.array([angle]))[0]
    return path


def main(ab_dir: str, clips: list[str]) -> int:
    for name in clips or ["walk", "opensim_walk", "turning_walk"]:
        clip = make_clip(name)
        tnames = list(clip.motion.names)
        truth_all = np.asarray(clip.motion.positions)
        truth = np.stack([truth_all[:, tnames.index(n)] if n in tnames else np.full(truth_all.shape[::2], np.nan)
                          for n in JOINT_NAMES], axis=1)
        path = np.load(f"{ab_dir}/{name}_anthropomorphic.npz")["path"]
        row = [name]
        for label, p in (("filter", path), ("oracle_shift", oracle(path, truth, clip.camera.center, False)),
                         ("oracle_shift_turn", oracle(path, truth, clip.camera.center, True))):
            a, r, _ = joint_errors(p, JOINT_NAMES, truth_all, tnames)
            row.append(f"{label} {a.mean():.1f} / {r.mean():.1f} (first {FIRST}: {a[:FIRST].mean():.1f} / "
                       f"{r[:FIRST].mean():.1f})")
        print("; ".join(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1], sys.argv[2:]))
