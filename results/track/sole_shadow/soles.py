"""Where a vtest track's soles sit against the foreground mask (issue 13 item 8, the sole term), no solve:
``PYTHONPATH=. python results/track/sole_shadow/soles.py RUN_DIR FRAMES > OUT.txt``.

RUN_DIR: a ``python -m problems.track.real_video`` output (its ``track.h5`` and ``vtest_camera.yml``). Per
frame: the MAP body's lowest foot row ``v_map`` (px, image rows grow downwards; the corners of the projected
foot quads, ``sole.quad_bottom``) and the feet's column span, then the lowest foreground row over those
columns within ``sole.SOLE_BAND_PX`` of ``v_map``, minus ``v_map`` (+ = the silhouette reaches below the
MAP's soles), in: the whole mask (``BackgroundModel.foreground_mask``, the background model of the tracker,
``inputs.BACKGROUND_FRAMES`` frames), his window's foreground (``video_follow.WindowFollower`` from the start
box, the identity gate) and the mask without shadow pixels (``foreground_mask(keep_shadows=False)``); last
the lowest row of his window's foreground anywhere, minus ``v_map``."""

import sys

import numpy as np

from problems.mocap.motion_file import read_motion
from problems.track.background import BackgroundModel
from problems.track.body_shape import BodyShape
from problems.track.camera import read_camera
from problems.track.inputs import BACKGROUND_FRAMES
from problems.track.likelihood_image import VideoFrames
from problems.track.real_video import START_BOX, VIDEO
from problems.track.sole import SOLE_BAND_PX, column_bottoms, quad_bottom
from problems.track.video_follow import WindowFollower


def lowest(mask: np.ndarray, r0: int, r1: int, a: int, c: int, v: float) -> float:
    """Lowest foreground row of mask rows r0..r1-1, columns a..c-1, minus v (NaN if none)."""
    b = column_bottoms(mask[r0:r1])[a:c]
    return float(b.max() + r0 - v) if b.size and b.max() >= 0 else float("nan")


def main(run_dir: str, frames: int) -> int:
    motion = read_motion(f"{run_dir}/track.h5")
    cam = read_camera(f"{run_dir}/vtest_camera.yml")
    video = VideoFrames(str(VIDEO), keep=2)
    picks = np.unique(np.linspace(0, video.n_frames - 1, min(BACKGROUND_FRAMES, video.n_frames)).astype(int))
    bg = BackgroundModel.fit([video[int(k)].copy() for k in picks])
    body = BodyShape(motion.names, height_m=1.75)
    feet = [i for i, p in enumerate(body.parts) if p.group == "feet"]
    window = WindowFollower(START_BOX)
    print(f"{run_dir}: frame | v_map (px) | feet columns | lowest foreground row - v_map: whole mask, his window, "
          f"shadow-free | his window's lowest row anywhere - v_map")
    for k in range(min(frames, motion.positions.shape[0])):
        mask = bg.foreground_mask(video[k])
        found = window.step(mask)
        his = found[0] if found is not None else np.zeros_like(mask)
        free = bg.foreground_mask(video[k], keep_shadows=False)
        q, w, _ = body.quads(cam, motion.positions[k][None], motion.names)
        bottom, left, right = quad_bottom(q[:, feet], w[:, feet])
        v, lo, hi = float(np.nanmax(bottom)), float(np.nanmin(left)), float(np.nanmax(right))
        r0, r1 = int(max(np.floor(v) - SOLE_BAND_PX, 0)), int(min(np.ceil(v) + SOLE_BAND_PX + 1, mask.shape[0]))
        a, c = int(max(np.floor(lo), 0)), int(min(np.ceil(hi) + 1, mask.shape[1]))
        rows = np.flatnonzero(his.any(axis=1))
        anywhere = rows.max() - v if rows.size else float("nan")
        print(f"{k:3d} | {v:6.1f} | {lo:4.0f}-{hi:4.0f} | {lowest(mask, r0, r1, a, c, v):+6.1f} "
              f"{lowest(his, r0, r1, a, c, v):+6.1f} {lowest(free, r0, r1, a, c, v):+6.1f} | {anywhere:+6.1f}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3 or not sys.argv[2].isdigit():
        print("usage: python results/track/sole_shadow/soles.py RUN_DIR FRAMES", file=sys.stderr)
        raise SystemExit(2)
    raise SystemExit(main(sys.argv[1], int(sys.argv[2])))
