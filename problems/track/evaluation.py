"""Evaluation of the tracker on synthetic monocular renders (issue 13 item 6):
``python -m problems.track.evaluation --out results/track``.

Clips (``synthetic_clips``): the shared walk, the OpenSim walk and a turning walk (the
shared walk bent onto a circular arc), rendered from a side view as noisy keypoints and
as video. Each is tracked exactly as the CLI does (``run_case``: the same initialisation
from the observations, on keypoints the MAP path refined by ``map_refine``; the 3D truth
is used only to score).

Metrics (HumanEva, ``synthetic_clips.joint_errors``): the mean over the joints common to
the tracker's body and the truth of the 3D distance (mm), per frame, then averaged over
frames: absolute, and pelvis-relative (both skeletons translated to their pelvis). The
occlusion case hides the legs (a box over the projected knees and feet) for 0.5 s from
1.0 s: walker prior against kinematic prior over the occluded second (onset + 1 s), and
the time until the error is back under the target after the box goes (within one stride?).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.cli import Parser, output_dir_problem
from problems.track.body_fit import keypoint_body
from problems.track.evaluation_report import TARGETS_MM, write_report
from problems.track.initialise import (best_phase, start_pose, start_reach, start_sampler, stature_from_keypoints,
                                      walking_line)
from problems.track.inputs import KEYPOINT_SIGMA_PX, Observations, with_part_models
from problems.track.pipeline import ANNEALING, PRIORS, TrackResult, make_prior, track, tracking_likelihood
from problems.track.priors.body_pose import BodyDimensions
from problems.track.resampling import resampler
from problems.track.smc import Annealing, LookAhead, SMCConfig
from problems.track.synthetic_clips import Clip, joint_errors, make_clip, observations, per_joint_rel_mm

STRIDE_S = 1.1


def run_case(clip: Clip, kind: str, prior_name: str, n_particles: int, seed: int = 0,
             obs: Observations | None = None, tau: int = 3, annealing: Annealing | None = ANNEALING,
             sigma_px: float = KEYPOINT_SIGMA_PX, laplace: bool = True, n_frames: int | None = None,
             fit_body: bool = True, angle_sd: float | None = None, keep_dir: Path | None = None,
             knee_max_deg: float | None = None, body_fit_seconds: float = 1.0, pre_swing_s: float | None = None,
             dims: BodyDimensions | None = None) -> dict:
    """Track one rendered clip as the CLI does; errors against the truth (mm) and timings
    (``filter_*``: of the filter's own MAP path, before ``map_refine``; None if not refined);
    ``angle_sd`` (rad per 30-Hz frame): the AW walker's angle diffusion instead of
    ``tracking_calibration.TRACKING_ANGLE_SD``; ``keep_dir``: also write the filter's MAP path
    and the refined one (T, J, 3) m there (``path_file``). Levers, off by default:
    ``knee_max_deg``: every knee row's flexion limited to this (deg) instead of Table 3.1's 180
    (``pipeline.make_prior(knee_max=...)``, both priors); ``body_fit_seconds``: the keypoint body fitted over
    this many seconds (10 frames a second, ``body_fit.keypoint_body``) instead of the first one;
    ``pre_swing_s``: the AW's ``WalkerPrior.pre_swing_s`` (s; 0: none; None: the tracker's
    ``pipeline.TRACKING_PRE_SWING_S``); ``dims``: the 3D body's segment lengths (m) instead of the
    default (video) or the keypoint fit (keypoints), the walkers' stature their hip-to-sole
    length / 0.53 (a diagnostic, e.g. lengths fitted to the truth: results/track/kp-depth)."""
    from problems.track.priors.body_pose import JOINT_NAMES
    from problems.track.priors.similarity import LEG_FRACTION_OF_HEIGHT

    obs = obs if obs is not None else observations(clip, kind, JOINT_NAMES, seed, sigma_px)
    height = clip.motion.subject.height_m
    if obs.keypoints is not None:
        n = max(2, int(round(obs.fps)))
        estimate = stature_from_keypoints(obs.keypoints[:n], obs.keypoint_names, obs.camera, obs.ground[:n])
        height = float(np.clip(estimate, 1.2, 2.2)) if np.isfinite(estimate) else 1.75
    if dims is not None:
        height = (dims.thigh + dims.shank + dims.ankle_height) / LEG_FRACTION_OF_HEIGHT
    knee_max = None if knee_max_deg is None else float(np.radians(knee_max_deg))
    prior, extra = make_prior(prior_name, obs.fps, height, dims=dims, likelihood=kind, knee_max=knee_max)
    _set_angle_sd(prior, angle_sd)
    _set_pre_swing(prior, pre_swing_s)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    guess = best_phase(prior, obs.likelihood, walking_line(obs.ground, obs.fps), rng, extra=extra,
                       reach_m=start_reach(kind))
    if obs.keypoints is not None and fit_body and dims is None:
        dims, height = keypoint_body(prior, obs, guess, seconds=body_fit_seconds,
                                     n_frames=int(round(10 * body_fit_seconds)))
        prior, extra = make_prior(prior_name, obs.fps, height, dims=dims, likelihood=kind, knee_max=knee_max)
        _set_angle_sd(prior, angle_sd)
        _set_pre_swing(prior, pre_swing_s)
        guess = best_phase(prior, obs.likelihood, walking_line(obs.ground, obs.fps), rng, extra=extra,
                           reach_m=start_reach(kind))
    obs = with_part_models(obs, start_pose(prior, guess, rng, extra), prior.joint_names, height)
    config = SMCConfig(n_particles=n_particles, ess_fraction=0.1, scheme=resampler("systematic"),
                       lookahead=None if tau < 0 else LookAhead(tau, 0.9, "current"), annealing=annealing)
    result = track(prior, tracking_likelihood(prior_name, obs.likelihood), start_sampler(prior, obs, guess, height, extra),
                   config, rng, prior_name, n_frames=n_frames, laplace=laplace)
    seconds = time.perf_counter() - start
    if keep_dir is not None:
        write_paths(path_file(keep_dir, clip.name, kind, prior_name, n_particles, seed), result)
    truth = np.asarray(clip.motion.positions)
    absolute, relative, common = joint_errors(result.joints, result.names, truth, clip.motion.names)
    mean_abs, mean_rel, _ = joint_errors(result.mean_joints, result.names, truth, clip.motion.names)
    filtered = None if result.smc_joints is None else joint_errors(result.smc_joints, result.names, truth,
                                                                   clip.motion.names)
    return {"clip": clip.name, "likelihood": kind, "prior": prior_name, "particles": n_particles, "seed": seed,
            "frames": len(absolute), "fps": obs.fps, "height_m": height, "abs_mm": float(np.mean(absolute)),
            "rel_mm": float(np.mean(relative)), "abs_per_frame": absolute.tolist(), "rel_per_frame": relative.tolist(),
            "joints": list(common), "seconds": seconds, "frames_per_second": len(absolute) / seconds,
            "timings": result.smc.timings, "resampled_fraction": float(result.smc.resampled.mean()),
            "status": result.status, "lost_at_frame": result.lost_at,
            "mean_abs_mm": float(np.mean(mean_abs)), "mean_rel_mm": float(np.mean(mean_rel)),
            "ess_median": float(np.median(result.smc.ess)),
            "stages_mean": None if result.smc.stages is None else float(np.mean(result.smc.stages)),
            "annealing": None if annealing is None else [annealing.ess_fraction, annealing.moves, annealing.max_stages],
            "keypoint_sigma_px": sigma_px if kind == "keypoints" else None,
            "fallen_fraction": None if result.fallen_fraction is None else result.fallen_fraction.tolist(),
            "log_likelihood": result.smc.log_likelihood, "laplace": laplace,
            "body": None if dims is None else dataclasses.asdict(dims),
            "angle_sd": None if not hasattr(prior, "angle_sd") else float(prior.angle_sd * obs.fps / 30.0),
            "torso_coupling": getattr(prior, "torso_coupling", None),
            "pre_swing_s": getattr(prior, "pre_swing_s", None),
            "filter_abs_mm": None if filtered is None else float(np.mean(filtered[0])),
            "filter_rel_mm": None if filtered is None else float(np.mean(filtered[1])),
            "filter_rel_per_frame": None if filtered is None else filtered[1].tolist(),
            "refine_seconds": result.refine_seconds,
            "rel_per_joint_mm": per_joint_rel_mm(result.joints, result.names, truth, clip.motion.names),
            "filter_rel_per_joint_mm": None if filtered is None else per_joint_rel_mm(
                result.smc_joints, result.names, truth, clip.motion.names)}


def path_file(keep_dir: Path, clip: str, kind: str, prior: str, n_particles: int, seed: int) -> Path:
    """Where ``run_case(keep_dir=...)`` writes a case's paths."""
    return Path(keep_dir) / f"{clip}_{kind}_{prior}_{n_particles}_s{seed}.npz"


def write_paths(path: Path, result: TrackResult) -> None:
    """The filter's MAP path ``filter_joints`` (before ``map_refine``; the track itself when not
    refined) and the track ``joints`` (T, J, 3) m of a ``pipeline.TrackResult``, atomically."""
    from problems.common.atomic import atomic_path

    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, filter_joints=result.joints if result.smc_joints is None else result.smc_joints,
                                joints=result.joints, names=np.array(result.names))


def _set_pre_swing(prior, pre_swing_s: float | None) -> None:
    """A walker prior's ``pre_swing_s`` set (s; None: the tracker's default kept; other priors unchanged)."""
    if pre_swing_s is not None and hasattr(prior, "pre_swing_s"):
        prior.pre_swing_s = float(pre_swing_s)


def _set_angle_sd(prior, angle_sd: float | None) -> None:
    """The walker's angle diffusion set to ``angle_sd`` rad per 30-Hz frame (None: unchanged)."""
    if angle_sd is not None and getattr(prior, "angle_sd", 0.0) > 0:
        prior.angle_sd = angle_sd * 30.0 / prior.fps


def occlusion_summary(walker: dict, kinematic: dict, occlusion: tuple[int, int], fps: float) -> dict:
    """Errors over the occluded second and the recovery time after the box goes."""
    a = occlusion[0]
    b = min(a + int(round(fps)), walker["frames"])
    target_rel, target_abs = TARGETS_MM["keypoints"]
    out = {}
    for name, case in (("walker", walker), ("kinematic", kinematic)):
        rel, ab = np.array(case["rel_per_frame"]), np.array(case["abs_per_frame"])
        under = (rel <= target_rel) & (ab <= target_abs)
        after = np.nonzero(under[occlusion[1]:])[0]
        out[name] = {"rel_mm": float(rel[a:b].mean()), "abs_mm": float(ab[a:b].mean()),
                     "recovery_s": float(after[0] / fps) if after.size else None}
    out["reduction"] = 1 - out["walker"]["rel_mm"] / out["kinematic"]["rel_mm"]
    out["pass_25_percent"] = bool(out["reduction"] >= 0.25)
    rec = out["walker"]["recovery_s"]
    out["pass_recovery"] = bool(rec is not None and rec <= STRIDE_S)
    return out


def _cached(out: Path, key: str, run) -> dict | None:
    """The case ``key`` from ``out/cases/key.json`` if an earlier (interrupted) run left it,
    else ``run()``, saved there atomically: reruns of the same command resume per case.
    ``run`` None (``--report-only``): None for a case not run."""
    import json

    from problems.common.atomic import atomic_path

    path = out / "cases" / f"{key}.json"
    if path.exists():
        return json.loads(path.read_text())
    if run is None:
        return None
    case = run()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(case))
    return case


def _occlusion_pair(out: Path, args, kp: dict) -> tuple[Clip, dict, dict, dict]:
    """The occluded walk, its walker and kinematic cases (same observations, cached) and
    :func:`occlusion_summary` of the pair."""
    from problems.track.priors.body_pose import JOINT_NAMES

    occluded = make_clip("walk", occlude=True)
    obs = observations(occluded, "keypoints", JOINT_NAMES, args.seed, args.keypoint_sigma)
    walker = _cached(out, "occluded_anthropomorphic",
                     lambda: run_case(occluded, "keypoints", "anthropomorphic", args.particles, obs=obs, **kp))
    kinematic = _cached(out, "occluded_kinematic",
                        lambda: run_case(occluded, "keypoints", "kinematic", args.particles, obs=obs, **kp))
    return occluded, walker, kinematic, occlusion_summary(walker, kinematic, occluded.occlusion, occluded.motion.fps)


def _occlusion_only(out: Path, args, kp: dict) -> int:
    """The occlusion pair alone (``--occlusion-only``): occlusion.json with both cases' summary."""
    import json

    from problems.common.atomic import atomic_path

    _, _, _, summary = _occlusion_pair(out, args, kp)
    summary["command"] = "python -m problems.track.evaluation " + " ".join(sys.argv[1:])
    with atomic_path(out / "occlusion.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=1))
    print(f"occlusion (seed {args.seed}): walker {summary['walker']['rel_mm']:.0f} mm, kinematic "
          f"{summary['kinematic']['rel_mm']:.0f} mm, reduction {100 * summary['reduction']:.0f} %", flush=True)
    return 0


def _video_cases(out: Path, args, clips: dict[str, Clip], priors: Sequence[str],
                 annealing: Annealing | None) -> list[dict]:
    """The video case of every clip and prior (cached per case)."""
    cases = []
    for name, clip in clips.items():
        for prior in priors:
            cases.append(_cached(out, f"{name}_video_{prior}", lambda: run_case(
                clip, "video", prior, args.video_particles, args.seed, tau=args.tau, annealing=annealing)))
            print(f"{name} video {prior}: abs {cases[-1]['abs_mm']:.0f} mm, rel {cases[-1]['rel_mm']:.0f} mm",
                  flush=True)
    return cases


def _video_only(out: Path, args, clips: dict[str, Clip], annealing: Annealing | None, command: str) -> int:
    """``--video-only``: the video cases of every prior of --priors and their report."""
    from problems.track.evaluation_report import write_video_report

    write_video_report(out, _video_cases(out, args, clips, args.priors, annealing), command)
    return 0


def _report_only(out: Path, args, clips: dict[str, Clip], command: str) -> int:
    """``--report-only``: the report of the keypoint cases, occlusion pair and sweep already in
    OUT/cases (nothing is run); the missing ones are listed in metrics.json as not run."""
    cases, missing = [], []
    for name in clips:
        for prior in args.priors:
            key = f"{name}_keypoints_{prior}"
            case = _cached(out, key, None)
            (cases.append(case) if case is not None else missing.append(key))
    walker, kinematic = _cached(out, "occluded_anthropomorphic", None), _cached(out, "occluded_kinematic", None)
    missing += [k for k, c in (("occluded_anthropomorphic", walker), ("occluded_kinematic", kinematic)) if c is None]
    occluded = make_clip("walk", occlude=True)
    occlusion = None if walker is None or kinematic is None else occlusion_summary(
        walker, kinematic, occluded.occlusion, occluded.motion.fps)
    sweep = []
    for n in args.sweep:
        key = f"walk_keypoints_{args.priors[0]}" if n == args.particles else f"sweep_{n}"
        case = _cached(out, key, None)
        (sweep.append(case) if case is not None else missing.append(f"sweep_{n}"))
    write_report(out, cases, walker, kinematic, occlusion, sweep, occluded.occlusion, command, not_run=missing)
    print(f"report of {len(cases)} keypoint cases; not run: {', '.join(missing) or 'none'}", flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m problems.track.evaluation",
               description="Track synthetic renders and report HumanEva-style errors (mm).")
    p.add_argument("--out", required=True, help="output directory (metrics CSV/JSON, LaTeX table, figures; "
                                                "cases/*.json per finished case: a rerun resumes)")
    p.add_argument("--particles", type=int, default=500, help="particles for the main cases (default 500)")
    p.add_argument("--video-particles", type=int, default=150, help="particles for the video cases (default 150)")
    p.add_argument("--sweep", type=int, nargs="*", default=[250, 500, 1000, 2000, 5000],
                   help="particle counts of the sweep (walk, keypoints)")
    p.add_argument("--priors", nargs="+", default=["anthropomorphic", "kinematic"], choices=PRIORS,
                   help="priors of the keypoint cases (default anthropomorphic kinematic); video: the first")
    p.add_argument("--no-video", action="store_true", help="skip the video-likelihood cases")
    p.add_argument("--video-only", action="store_true",
                   help="only the video cases, one per clip and prior of --priors (no keypoint cases, occlusion "
                        "or sweep); metrics.csv/json, table.tex and errors_per_frame of those")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: write the report (metrics, table, figures) from the cases already in "
                        "OUT/cases, listing the missing ones as not run")
    p.add_argument("--occlusion-only", action="store_true",
                   help="only the occlusion pair (walker and kinematic prior); writes occlusion.json")
    p.add_argument("--seed", type=int, default=0, help="random seed of renders and filters")
    p.add_argument("--tau", type=int, default=-1, help="look-ahead tau (3.24) of every case; -1 (default): plain "
                                                       "ESS resampling")
    p.add_argument("--moves", type=int, default=ANNEALING.moves,
                   help=f"Metropolis sweeps per annealing stage (default {ANNEALING.moves}); 0: no annealing")
    p.add_argument("--video-moves", type=int, default=1, help="the same for the video cases (default 1)")
    p.add_argument("--angle-sd", type=float, default=None,
                   help="AW walker angle diffusion (rad per 30-Hz frame; default "
                        "tracking_calibration.TRACKING_ANGLE_SD)")
    p.add_argument("--keypoint-sigma", type=float, default=KEYPOINT_SIGMA_PX,
                   help=f"keypoint likelihood scale (px, default {KEYPOINT_SIGMA_PX:g})")
    p.add_argument("--knee-max", type=float, default=None,
                   help="knee flexion limit of both priors' knee rows (deg; default Table 3.1's 180)")
    p.add_argument("--body-fit-seconds", type=float, default=1.0,
                   help="keypoint body fitted over this many first seconds (10 frames a second; default 1)")
    p.add_argument("--pre-swing", type=float, default=None,
                   help="s after each heel strike the AW's trailing knee keeps the stance-knee row (default: "
                        "pipeline.TRACKING_PRE_SWING_S by likelihood, keypoints 0.1, video 0; 0: none)")
    p.add_argument("--keep-paths", action="store_true",
                   help="also write each keypoint case's filter MAP path and track to OUT/paths/*.npz")
    args = p.parse_args(argv)
    if min(args.particles, args.video_particles, *args.sweep) < 10:
        p.error("--particles, --video-particles and --sweep counts must be >= 10")
    if args.moves < 0 or args.video_moves < 0 or not args.keypoint_sigma > 0:
        p.error("--moves and --video-moves must be >= 0, --keypoint-sigma > 0")
    if args.angle_sd is not None and not args.angle_sd > 0:
        p.error("--angle-sd must be > 0")
    if not (args.knee_max is None or 0 < args.knee_max <= 180) or not 0.1 <= args.body_fit_seconds <= 10:
        p.error("--knee-max must be in (0, 180] deg and --body-fit-seconds in [0.1, 10]")
    if args.pre_swing is not None and not 0 <= args.pre_swing <= 0.5:
        p.error("--pre-swing must be in [0, 0.5] s")
    if args.video_only and (args.no_video or args.occlusion_only):
        p.error("--video-only excludes --no-video and --occlusion-only")
    if args.report_only and (args.video_only or args.occlusion_only):
        p.error("--report-only excludes --video-only and --occlusion-only")
    if problem := output_dir_problem(args.out):
        p.error(problem)
    out = Path(args.out)
    annealing = lambda m: None if m == 0 else replace(ANNEALING, moves=m)  # noqa: E731
    kp = dict(seed=args.seed, tau=args.tau, annealing=annealing(args.moves), sigma_px=args.keypoint_sigma,
              angle_sd=args.angle_sd, keep_dir=out / "paths" if args.keep_paths else None,
              knee_max_deg=args.knee_max, body_fit_seconds=args.body_fit_seconds, pre_swing_s=args.pre_swing)
    cases = []
    if args.occlusion_only:
        return _occlusion_only(out, args, kp)
    clips = {name: make_clip(name) for name in ("walk", "opensim_walk", "turning_walk")}
    command = "python -m problems.track.evaluation " + " ".join(argv if argv is not None else sys.argv[1:])
    if args.video_only:
        return _video_only(out, args, clips, annealing(args.video_moves), command)
    if args.report_only:
        return _report_only(out, args, clips, command)
    for name, clip in clips.items():
        for prior in args.priors:
            cases.append(_cached(out, f"{name}_keypoints_{prior}",
                                 lambda: run_case(clip, "keypoints", prior, args.particles, **kp)))
            print(f"{name} keypoints {prior}: abs {cases[-1]['abs_mm']:.0f} mm, rel {cases[-1]['rel_mm']:.0f} mm",
                  flush=True)
    occluded, walker, kinematic, occlusion = _occlusion_pair(out, args, kp)
    print(f"occlusion: walker {occlusion['walker']['rel_mm']:.0f} mm, kinematic {occlusion['kinematic']['rel_mm']:.0f} mm",
          flush=True)
    sweep = []
    for n in args.sweep:
        key = f"walk_keypoints_{args.priors[0]}" if n == args.particles else f"sweep_{n}"  # the same run
        sweep.append(_cached(out, key, lambda: run_case(clips["walk"], "keypoints", args.priors[0], n, **kp)))
        print(f"sweep N={n}: rel {sweep[-1]['rel_mm']:.0f} mm, {sweep[-1]['seconds']:.0f} s", flush=True)
    if not args.no_video:
        cases += _video_cases(out, args, clips, args.priors[:1], annealing(args.video_moves))
    write_report(out, cases, walker, kinematic, occlusion, sweep, occluded.occlusion, command)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
