"""Issue 13 item 8, the real video: ``python -m problems.track.real_video --out results/track/vtest``.

OpenCV's vtest.avi (768x576, 10 Hz, no ground truth). Steps, all reproducible:

1. Camera (``problems.track.calibrate``): no distortion, principal point at the centre,
   pitch, roll, height and focal length fitted to the foot and head pixels of six upright
   people (three in frame 0, three in frame 100; measured by hand, ``PEOPLE``) of an
   assumed stature of 1.75 m. World: z up, ground z = 0, camera above the origin.
2. Tracking: exactly the CLI, ``python -m problems.track vtest.avi --camera cam.yml
   --out track.h5 --video overlay.mp4 --start-box ...`` on the pedestrian who walks alone
   on the left (``START_BOX`` around him in frame 0), ``FRAMES`` frames.
3. Overlap: per frame, the fraction of the projected MAP body's pixels that the background
   model marks as foreground (``background.foreground_overlap``; the background model of
   25 frames spread over the video), and the fraction on HIS foreground (``person_overlap``:
   the foreground inside the window that ``video_follow.WindowFollower`` moves from the start
   box; the other people's pixels outside it do not count), written as overlap.csv and a
   figure; in summary.json their means, the frames above 0.5 and the first frame the person
   overlap is not above 0.5.
4. Where the track leaves him (``problems.track.video_follow``): his foreground blob followed
   from the start box without the tracker, per frame the projected MAP pelvis's offset from
   its centroid (px), the MAP ground speed, ESS and fallen fraction (follow.csv); in
   summary.json the first frame the offset exceeds ``LEFT_PX``, the first frame his blob is
   1.5 times its first second's median area (merged with another person's), and the
   largest one-frame drop of the MAP pelvis in the image; the same offset from the
   WindowFollower's centre (his place through merges: ``offset_window_px``, its mean, max,
   the frames over ``LEFT_PX`` and the first one).
"""

from __future__ import annotations

import csv
import io
import json
import shutil
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import BAD_INPUT, Parser, output_dir_problem

VIDEO = Path(__file__).resolve().parents[3] / "shared" / "data" / "video" / "vtest.avi"
PEOPLE = ((268, 307, 267, 220), (516, 231, 515, 157), (660, 318, 661, 241),
          (231, 93, 229, 61), (394, 254, 393, 178), (600, 232, 601, 155))
"""(foot x, foot y, head x, head y) px of six upright people (frames 0 and 100)."""
IMAGE_SIZE = (768, 576)
"""vtest.avi's frame size (width, height) px."""
START_BOX = (235, 205, 305, 325)
FRAMES = 60
LEFT_PX = 20.0
"""Offset (px) of the MAP pelvis from the person's blob centroid counted as leaving him (~0.4 m
at his 34 m)."""


def main(argv: Sequence[str] | None = None) -> int:
    """Run steps 1-3 into ``--out``; 0 done, 1 track lost (written, status failed), 2 bad input."""
    from problems.track import calibrate
    from problems.track.cli import main as track_main
    from problems.track.background import BackgroundModel, foreground_overlap
    from problems.track.body_shape import BodyShape
    from problems.track.camera import read_camera
    from problems.track.likelihood_image import VideoFrames
    from problems.track.pipeline import PRIORS
    from problems.common.figures import save_figure, subplots
    from problems.mocap.motion_file import read_motion

    p = Parser(prog="python -m problems.track.real_video", description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--video", default=str(VIDEO), help="the video (default ../shared/data/video/vtest.avi)")
    p.add_argument("--frames", type=int, default=FRAMES, help=f"frames to track (default {FRAMES})")
    p.add_argument("--particles", type=int, default=500, help="particles (default 500)")
    p.add_argument("--prior", choices=PRIORS, default="anthropomorphic", help="motion prior (default anthropomorphic)")
    p.add_argument("--moves", type=int, default=1,
                   help="Metropolis sweeps per annealing stage (track's --moves; default 1; 0: no annealing)")
    args = p.parse_args(argv)
    if args.moves < 0:
        p.error(f"--moves must be >= 0, got {args.moves}")
    if args.frames < 2 or args.particles < 10:
        p.error(f"need --frames >= 2 and --particles >= 10, got {args.frames} and {args.particles}")
    try:  # check the video before anything is written
        size = VideoFrames(args.video, keep=1).image_size
    except ValueError as e:
        p.error(str(e))
    if tuple(size) != IMAGE_SIZE:  # PEOPLE and START_BOX are vtest.avi's pixels
        p.error(f"{args.video}: frames are {size[0]}x{size[1]}, this procedure is vtest.avi's "
                f"{IMAGE_SIZE[0]}x{IMAGE_SIZE[1]}")
    if problem := output_dir_problem(args.out):
        p.error(problem)
    out = Path(args.out)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    cam = out / "vtest_camera.yml"
    people = [a for q in PEOPLE for a in ("--person", *map(str, q))]
    code = calibrate.main(["--image-size", *map(str, IMAGE_SIZE), *people, "--person-height", "1.75", "--fit-focal",
                           "--out", str(cam)])
    if code != 0:
        return BAD_INPUT
    track = out / "track.h5"
    try:
        code = track_main([args.video, "--camera", str(cam), "--out", str(track), "--video", str(out / "overlay.mp4"),
                           "--particles", str(args.particles), "--frames", str(args.frames), "--prior", args.prior,
                           "--height", "1.75", "--start-box", *map(str, START_BOX), "--quiet", "--moves",
                           str(args.moves)])
    except SystemExit as e:  # the track's one-line error (bad input) is printed already
        code = e.code if isinstance(e.code, int) else BAD_INPUT
    if code not in (0, 1):  # 1: written, but the track was lost (status "failed" in track.h5)
        for written in (cam, track, out / "overlay.mp4"):  # bad input: nothing written
            written.unlink(missing_ok=True)
        if created:
            shutil.rmtree(out, ignore_errors=True)
        return code
    motion = read_motion(track)
    camera = read_camera(cam)
    video = VideoFrames(args.video, keep=2)
    picks = np.unique(np.linspace(0, video.n_frames - 1, 25).astype(int))
    background = BackgroundModel.fit([video[int(k)].copy() for k in picks])
    body = BodyShape(motion.names, height_m=1.75)
    masks = [background.foreground_mask(video[k]) for k in range(motion.positions.shape[0])]
    overlap = [foreground_overlap(mask, camera, body, X, motion.names) for mask, X in zip(masks, motion.positions)]
    try:
        his, centres = _his_pixels(masks)
    except ValueError as e:  # no person in the start box on frame 0: nothing to follow or compare with
        his, centres, follow = [np.zeros_like(m) for m in masks], None, {"follow_error": str(e)}
    on_him = [foreground_overlap(pixels, camera, body, X, motion.names) for pixels, X in zip(his, motion.positions)]
    if centres is not None:
        follow = _follow(out, masks, camera, motion, track, centres)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "time_s", "foreground_overlap", "person_overlap"])
    for k, (v, p) in enumerate(zip(overlap, on_him)):
        w.writerow([k, f"{k / motion.fps:.2f}", f"{v:.4f}", f"{p:.4f}"])
    with atomic_path(out / "overlap.csv") as tmp:
        tmp.write_text(buf.getvalue())
    fig, ax = subplots(figsize=(6, 3.2))
    ax.plot(np.arange(len(overlap)) / motion.fps, overlap, "o-", ms=3, label="on any foreground")
    ax.plot(np.arange(len(overlap)) / motion.fps, on_him, "s-", ms=2, label="on his window's foreground")
    ax.set(xlabel="time (s)", ylabel="projected body on foreground (fraction)", ylim=(0, 1))
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "overlap.png")
    given = sys.argv[1:] if argv is None else list(argv)
    summary = {"command": " ".join(["python -m problems.track.real_video", *given]), "frames": len(overlap),
               "overlap_mean": float(np.nanmean(overlap)), "overlap_median": float(np.nanmedian(overlap)),
               "overlap_first_second": float(np.nanmean(overlap[:int(round(motion.fps))])),
               "frames_over_half": int(np.sum(np.asarray(overlap) > 0.5)),
               "person_overlap_mean": float(np.nanmean(on_him)),
               "person_frames_over_half": int(np.sum(np.asarray(on_him) > 0.5)),
               "first_frame_person_overlap_under_half": (int(np.flatnonzero(~(np.asarray(on_him) > 0.5))[0])
                                                         if not np.all(np.asarray(on_him) > 0.5) else None),
               "particles": args.particles,
               "moves": args.moves,
               "prior": args.prior, "start_box": START_BOX, "track_exit_code": code, **follow}
    with atomic_path(out / "summary.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    print(f"overlap: mean {summary['overlap_mean']:.2f}, median {summary['overlap_median']:.2f}, "
          f"{summary['frames_over_half']}/{len(overlap)} frames > 0.5")
    return 0


def _his_pixels(masks: Sequence[np.ndarray]) -> tuple[list[np.ndarray], np.ndarray]:
    """His foreground pixels per frame (h, w bool; none where the window is empty) and the
    WindowFollower's centres (T, 2) px from the start box; ValueError if frame 0 has no person in
    the box."""
    from problems.track.video_follow import WindowFollower

    window = WindowFollower(START_BOX)
    his, centres = [], []
    for mask in masks:
        found = window.step(mask)
        his.append(found[0] if found is not None else np.zeros_like(mask))
        centres.append(window.last.copy())
    return his, np.array(centres)


def _follow(out: Path, masks, camera, motion, track: Path, window: np.ndarray) -> dict:
    """Step 4: follow.csv and the summary's numbers of where the MAP body leaves the person;
    ``window`` (T, 2) px: the WindowFollower's centres (his place through merges)."""
    import h5py

    from problems.track.video_follow import follow_blob, follow_table

    with h5py.File(track, "r") as f:  # a kinematic track has no fallen walkers
        ess = f["track/ess"][()]
        fallen = f["track/fallen_fraction"][()] if "track/fallen_fraction" in f else np.zeros(len(ess))
    try:
        blob = follow_blob(masks, START_BOX)
    except ValueError as e:  # no person in the start box: nothing to compare with
        return {"follow_error": str(e)}
    table = follow_table(camera, motion.positions, motion.names, motion.fps, blob, ess, fallen)
    table["window_u_px"], table["window_v_px"] = window[:, 0], window[:, 1]
    table["offset_window_px"] = np.hypot(table["pelvis_u_px"] - window[:, 0], table["pelvis_v_px"] - window[:, 1])
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", *table])
    for k in range(len(masks)):
        w.writerow([k, *(f"{table[key][k]:.4g}" for key in table)])
    with atomic_path(out / "follow.csv") as tmp:
        tmp.write_text(buf.getvalue())
    offset = np.hypot(table["offset_u_px"], table["offset_v_px"])
    left = np.flatnonzero(offset > LEFT_PX)
    drop = np.diff(table["pelvis_v_px"])  # image v grows downwards: a falling pelvis
    area = table["blob_area_px"]
    merged = np.flatnonzero(area > 1.5 * np.nanmedian(area[:int(round(motion.fps))]))
    off_window = np.flatnonzero(table["offset_window_px"] > LEFT_PX)
    return {"offset_px_first_second": float(np.nanmean(offset[:int(round(motion.fps))])),
            "offset_window_px_mean": float(np.nanmean(table["offset_window_px"])),
            "offset_window_px_max": float(np.nanmax(table["offset_window_px"])),
            "frames_offset_window_over_left_px": int(off_window.size),
            "first_frame_offset_window_over_left_px": int(off_window[0]) if off_window.size else None,
            "first_frame_blob_merged": int(merged[0]) if merged.size else None,
            "first_frame_offset_over_left_px": int(left[0]) if left.size else None, "left_px": LEFT_PX,
            "largest_pelvis_drop_px": float(np.nanmax(drop)), "largest_pelvis_drop_frame": int(np.nanargmax(drop)) + 1,
            "first_frame_all_fallen": int(np.flatnonzero(fallen >= 1)[0]) if np.any(fallen >= 1) else None}


if __name__ == "__main__":
    raise SystemExit(main())
