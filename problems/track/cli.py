"""``python -m problems.track INPUT --camera cam.yml --out track.h5``: track one walking
person in a video or a keypoint file with a physics prior (thesis ch. 3.4, 4.2).

INPUT is a FORMATS.md keypoint file (.h5/.hdf5) or a video (.avi, .mp4, ...). The output
is a FORMATS.md motion file of the MAP 3D trajectory (world frame of the camera file, z up,
ground z = 0; on keypoints refined on them after the filter, ``map_refine``, the filter's own
path in ``/track/smc_map_positions``), so ``python -m problems.smooth track.h5`` smooths the track, plus a
``/track`` group (``pipeline.write_track``). Progress is printed per frame on stderr.
The first frame's state is set from the observations (``initialise``: ground track,
heading and speed from the first second; keypoints: the body fitted to the first frames,
video: phase and stance leg by the likelihood of frame 0), never from a 3D truth. Each
frame's likelihood enters annealed, with Metropolis moves (``--moves``, ``smc.Annealing``). Bad input: one line on stderr, exit 2, nothing written.
A lost track (every walker fell) is written with /track status "failed" and exit 1.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.cli import BAD_INPUT, Parser, output_problem
from problems.mocap.keypoints import KeypointsError
from problems.track.camera import CameraError
from problems.track.body_fit import keypoint_body
from problems.track.initialise import (InitialisationError, best_phase, start_pose, start_reach, start_sampler,
                                      stature_from_keypoints, walking_line)
from problems.track.inputs import (KEYPOINT_SIGMA_PX, VIDEO_SUFFIXES, InputError, Observations, load_keypoints,
                                   load_video, with_part_models)
from problems.track.pipeline import ANNEALING, PRIORS, TrackResult, make_prior, track, tracking_likelihood, write_track
from problems.track.resampling import SCHEMES, resampler
from problems.track.smc import Annealing, LookAhead, SMCConfig

KEYPOINT_SUFFIXES = (".h5", ".hdf5")
DEFAULT_HEIGHT_M = 1.75
STATURE_RANGE_M = (1.2, 2.2)


def build_parser() -> Parser:
    p = Parser(prog="python -m problems.track",
               description="Track a walking person in a video or a 2D keypoint file with a physics-based "
                           "motion prior (SMC, thesis ch. 3.4/4.2); writes the MAP 3D trajectory as a motion file.")
    p.add_argument("input", help="keypoint file (.h5, FORMATS.md) or video (.avi/.mp4)")
    p.add_argument("--camera", help="camera file (OpenCV FileStorage .yml/.xml: K, dist, R, t, image_size; "
                                    "world metres, z up, ground z = 0); optional for a keypoint file with /camera")
    p.add_argument("--out", required=True, help="output motion file (.h5) with the /track group")
    p.add_argument("--particles", type=int, default=1000, help="number of particles N (default 1000; thesis 5000)")
    p.add_argument("--prior", choices=PRIORS, default="anthropomorphic", help="motion prior (default anthropomorphic)")
    p.add_argument("--video", help="write an overlay video (.mp4) of the projected MAP body")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--frames", type=int, help="track only the first FRAMES frames")
    p.add_argument("--resampling", choices=sorted(SCHEMES), default="systematic", help="resampling scheme")
    p.add_argument("--ess-fraction", type=float, default=0.1,
                   help="resample when N_eff < this fraction of N (default 0.1: 500 of 5000 as in the thesis)")
    p.add_argument("--tau", type=int, default=3, help="look-ahead frames beyond the next (3.24); -1: no look-ahead")
    p.add_argument("--gamma", type=float, default=0.9, help="look-ahead mixture weight gamma (default 0.9)")
    p.add_argument("--trigger", choices=("lookahead", "current"), default="current",
                   help="resampling trigger: N_eff of the look-ahead weights (thesis 3.25, tau+1 extra frames "
                        "simulated per frame) or of the current weights (look-ahead simulated only when resampling)")
    p.add_argument("--keypoint-sigma", type=float, default=KEYPOINT_SIGMA_PX,
                   help=f"scale of the Student-t keypoint likelihood (px, default {KEYPOINT_SIGMA_PX:g}: "
                        "detector noise plus body-model mismatch)")
    p.add_argument("--moves", type=int, default=ANNEALING.moves,
                   help=f"Metropolis sweeps per annealing stage of each frame's update (default {ANNEALING.moves}); "
                        "0: no annealing (the plain bootstrap update)")
    p.add_argument("--anneal-ess", type=float, default=ANNEALING.ess_fraction,
                   help=f"each annealing stage keeps this fraction of N_eff (default {ANNEALING.ess_fraction:g})")
    p.add_argument("--height", type=float,
                   help="the person's stature (m); default: estimated from the keypoints (head above the feet), "
                        "1.75 m for video")
    p.add_argument("--start-box", type=float, nargs=4, metavar=("X0", "Y0", "X1", "Y1"),
                   help="video: image box (px) around the person to track in the first frame")
    p.add_argument("--fps", type=float, help="video: frame rate (Hz) if the file lacks it")
    p.add_argument("--quiet", action="store_true", help="no per-frame progress")
    return p


def _check(args, parser: Parser) -> None:
    if args.particles < 10:
        parser.error(f"--particles must be >= 10, got {args.particles}")
    if not 0 < args.ess_fraction <= 1:
        parser.error(f"--ess-fraction must be in (0, 1], got {args.ess_fraction}")
    if not 0 < args.gamma <= 1:
        parser.error(f"--gamma must be in (0, 1], got {args.gamma}")
    if args.frames is not None and args.frames < 2:
        parser.error(f"--frames must be >= 2, got {args.frames}")
    if args.moves < 0 or not 0 < args.anneal_ess < 1:
        parser.error(f"--moves must be >= 0 and 0 < --anneal-ess < 1, got {args.moves}, {args.anneal_ess}")
    if not args.keypoint_sigma > 0:
        parser.error(f"--keypoint-sigma must be > 0, got {args.keypoint_sigma}")
    if args.height is not None and not args.height > 0.5:
        parser.error(f"--height must be > 0.5 m, got {args.height}")
    if args.fps is not None and not args.fps > 0:
        parser.error(f"--fps must be > 0 Hz, got {args.fps}")
    box = args.start_box
    if box is not None and not (np.all(np.isfinite(box)) and box[0] < box[2] and box[1] < box[3]):
        parser.error(f"--start-box needs finite X0 < X1, Y0 < Y1 (px), got {' '.join(f'{v:g}' for v in box)}")
    if Path(args.out).suffix.lower() not in KEYPOINT_SUFFIXES:
        parser.error(f"--out must end in .h5 or .hdf5, got {args.out}")
    if args.video and Path(args.video).suffix.lower() != ".mp4":
        parser.error(f"--video must end in .mp4, got {args.video}")
    for target in (args.out, args.video):
        if target and (problem := output_problem(target)):
            parser.error(problem)
    if not Path(args.input).is_file():
        parser.error(f"{args.input}: {'not a regular file' if Path(args.input).exists() else 'no such file'}")
    if args.camera is not None and not Path(args.camera).is_file():
        parser.error(f"{args.camera}: {'not a regular file' if Path(args.camera).exists() else 'no such camera file'}")


def load(args: argparse.Namespace, joint_names: Sequence[str]) -> Observations:
    """The observations the parsed CLI ``args`` name (keypoint file or video + camera), with
    ``joint_names`` the prior's joints; raises InputError and the readers' one-line errors."""
    suffix = Path(args.input).suffix.lower()
    if suffix in KEYPOINT_SUFFIXES:
        return load_keypoints(args.input, args.camera, joint_names, args.keypoint_sigma)
    if suffix in VIDEO_SUFFIXES:
        if args.camera is None:
            raise InputError("a video needs --camera")
        return load_video(args.input, args.camera, joint_names, args.height or DEFAULT_HEIGHT_M, args.start_box,
                          args.fps)
    raise InputError(f"{args.input}: unknown input type {suffix!r}; give a keypoint file (.h5) or a video "
                     f"({', '.join(VIDEO_SUFFIXES)})")


def estimate_height(obs: Observations) -> float:
    """Stature (m) from the keypoints (``initialise.stature_from_keypoints`` over the first
    second), clipped to STATURE_RANGE_M; DEFAULT_HEIGHT_M without keypoints or head."""
    if obs.keypoints is None:
        return DEFAULT_HEIGHT_M
    n = min(len(obs.keypoints), max(2, int(round(obs.fps))))
    h = stature_from_keypoints(obs.keypoints[:n], obs.keypoint_names, obs.camera, obs.ground[:n])
    return float(np.clip(h, *STATURE_RANGE_M)) if np.isfinite(h) else DEFAULT_HEIGHT_M


def write_overlay(path: str, obs: Observations, result: TrackResult) -> int:
    """The input (video frames, or the keypoints as dots on grey) with the MAP body drawn."""
    import cv2

    from problems.track.body_shape import BodyShape
    from problems.track.render import draw_body, write_video

    body = BodyShape(result.names)
    w, h = obs.camera.image_size

    def frames():
        for k in range(result.joints.shape[0]):
            image = obs.frames[k].copy() if obs.frames is not None else np.full((h, w, 3), 200, np.uint8)
            layer = image.copy()
            draw_body(layer, body, obs.camera, result.joints[k], result.names)
            image = cv2.addWeighted(layer, 0.6, image, 0.4, 0)
            if obs.keypoints is not None:
                for x, y in obs.keypoints[k]:
                    if np.isfinite(x) and np.isfinite(y):
                        cv2.circle(image, (int(round(x)), int(round(y))), 3, (0, 0, 255), -1)
            cv2.putText(image, f"{k}", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1)
            yield image

    return write_video(path, frames(), result.fps, (w, h))


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _check(args, parser)
    try:
        from problems.track.priors.body_pose import JOINT_NAMES
        obs = load(args, JOINT_NAMES)
        guess = walking_line(obs.ground, obs.fps)
    except (InputError, InitialisationError, KeypointsError, CameraError, ValueError, OSError) as exc:
        parser.error(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    height = args.height if args.height is not None else estimate_height(obs)
    prior, extra = make_prior(args.prior, obs.fps, height, likelihood=obs.kind)
    rng = np.random.default_rng(args.seed)
    line = guess
    guess = best_phase(prior, obs.likelihood, line, rng, extra=extra, reach_m=start_reach(obs.kind))
    if obs.keypoints is not None:  # segment lengths (and so the stature) from the keypoints
        dims, fitted = keypoint_body(prior, obs, guess)
        height = args.height if args.height is not None else fitted
        prior, extra = make_prior(args.prior, obs.fps, height, dims=dims, likelihood=obs.kind)
        guess = best_phase(prior, obs.likelihood, line, rng, extra=extra, reach_m=start_reach(obs.kind))
    obs = with_part_models(obs, start_pose(prior, guess, rng, extra), prior.joint_names, height)
    config = SMCConfig(n_particles=args.particles, ess_fraction=args.ess_fraction,
                       scheme=resampler(args.resampling),
                       lookahead=None if args.tau < 0 else LookAhead(args.tau, args.gamma, args.trigger),
                       annealing=None if args.moves == 0 else Annealing(args.anneal_ess, args.moves,
                                                                        ANNEALING.max_stages))

    def progress(frame: int, ess: float) -> None:
        if not args.quiet:
            print(f"frame {frame + 1}/{n_frames}  ESS {ess:7.1f}", file=sys.stderr)

    n_frames = obs.n_frames if args.frames is None else min(args.frames, obs.n_frames)
    info = {"input": os.fspath(args.input), "seed": np.int64(args.seed), "initial_position": np.array(guess.position),
            "initial_heading_rad": guess.heading, "initial_speed_kmh": guess.speed_kmh,
            "initial_phase": guess.phase, "initial_stance_left": bool(guess.stance_left), "height_m": height,
            "keypoint_sigma_px": args.keypoint_sigma, "annealing_moves": np.int64(args.moves),
            "annealing_ess_fraction": args.anneal_ess}
    try:
        result = track(prior, tracking_likelihood(args.prior, obs.likelihood),
                       start_sampler(prior, obs, guess, height, extra), config, rng, args.prior,
                       n_frames=n_frames, progress=progress, info=info)
    except FloatingPointError as exc:
        print(f"error: tracking failed: {exc}", file=sys.stderr)
        return 1
    try:
        write_track(args.out, result, source=f"python -m problems.track ({obs.source}, prior {args.prior})")
        print(f"{args.out}: {n_frames} frames, {args.particles} particles, prior {args.prior}, "
              f"log-likelihood {result.smc.log_likelihood:.1f}, {result.fps_achieved:.2f} frames/s, "
              f"status {result.status}")
        if args.video:
            n = write_overlay(args.video, obs, result)
            print(f"{args.video}: {n} frames")
    except OSError as exc:  # an unwritable output the up-front check could not foresee
        print(f"error: cannot write: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return BAD_INPUT
    if result.status != "ok":
        print(f"error: track lost: every walker had fallen by frame {result.lost_at} "
              f"(written with /track status 'failed')", file=sys.stderr)
        return 1
    return 0
