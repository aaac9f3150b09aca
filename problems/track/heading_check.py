"""Why the video tracker's heading drifts: ``python -m problems.track.heading_check``.

Tracks the first ``--frames`` frames of a synthetic video render exactly as the evaluation's
video cases do (``evaluation.run_case``: observations, phase search, per-part mixtures at the
start pose, annealed update with one sweep per stage, no look-ahead) and records, per frame:

* the heading error (deg) of the MAP path, and the mean and sd over the particles of the
  propagated set (the prior's prediction, before weighting) and of the weighted set; the
  heading is that of the hip axis (forward = the left-minus-right hip vector turned -90 deg
  about z, rad ccw from world x), so it is the pelvis's (torso's) yaw for every prior;
* for walker priors the weighted set's mean plane heading (``WalkerState.heading``: the
  direction the walker steps in, set from the torso heading at each heel strike) and mean
  torso heading (DOF ``torso_up``), both as errors against the truth's hip-axis heading;
* the image log-likelihood of the best particle of the weighted set, of the MAP path's pose
  and of the truth's pose seen through the tracker's body (the truth's joints of the
  tracker's joint names, the flow term from the truth's previous frame). The MAP path and
  the truth are scored together in one call (the same part weights);
* the effective sample size, the fraction of fallen walkers, the weighted set's fraction
  with the left leg in stance, and the MAP pelvis's error in the camera frame (mm: image
  right, image down, depth along the optical axis); and over the run, the heel strikes of the MAP path and of the
  truth (:func:`heel_strikes`): where a lost track's gait timing left the truth's, and per MAP
  step the split of the depth drift (:func:`step_split`: step length, step direction, stance
  heel placement and slide against the truth's).

If the truth's log-likelihood exceeds the best particle's on most frames, the likelihood
prefers the truth and the filter has lost its neighbourhood (a search failure, not a
likelihood bias). Units: mm for the joint errors, deg for headings, natural log units.

The walker is the video tracker's (``pipeline.make_prior(..., likelihood="video")``: its
torso heading springs towards the plane heading with ``tracking_calibration.TRACKING_TORSO_COUPLING``);
``--torso-coupling K`` sets that spring (``WalkerPrior.torso_coupling``, 1/s^2; 0: none).
Further experiments: ``--image`` (options of the image likelihood), ``--moves`` and
``--anneal-ess`` (the annealed update), ``--start-heading`` (the start's heading instead of the
walking line's), ``--phases`` and ``--start-reach`` (the start's phase
search: ``initialise.best_phase``, each candidate at its best ground offset; 0: at the walking
line's point, the search before 345ca04).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import Parser, output_problem

IMAGE_OPTIONS = ("stride", "part_weight", "flow_weight", "outlier", "edge_px", "sole_sd_px", "sole_shadow_free",
                 "sole_gate")
"""Keyword options of ``likelihood_image.ImageLikelihood`` that ``--image`` may set."""

CLIPS = ("walk", "turning_walk")
"""Clips whose truth has every joint of the tracker's body (the OpenSim walk has no neck)."""


def hip_heading(joints: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """Heading (rad, ccw about z from world x) of the hip axis of joints (..., J, 3): the
    left-minus-right hip vector turned -90 deg about the vertical."""
    d = joints[..., list(names).index("l_hip"), :] - joints[..., list(names).index("r_hip"), :]
    return np.arctan2(-d[..., 0], d[..., 1])


STRIKE_RISE_M = 0.03
"""A heel is down when it is within 3 cm of its lowest height over the clip."""


def wrapped_deg(angle_rad: np.ndarray) -> np.ndarray:
    """Angles (rad) as degrees in [-180, 180)."""
    return (np.degrees(angle_rad) + 180.0) % 360.0 - 180.0


def heel_strikes(z: np.ndarray, rise_m: float = STRIKE_RISE_M) -> list[int]:
    """Frames at which a heel height track z (T,) m comes down through ``rise_m`` above its
    lowest value (a heel strike, to within a frame)."""
    z = np.asarray(z, float)
    low = z <= np.nanmin(z) + rise_m
    return [int(k) for k in np.flatnonzero(low[1:] & ~low[:-1]) + 1]


def step_split(path: np.ndarray, truth: np.ndarray, names: Sequence[str], camera_R: np.ndarray,
               strikes: dict, match_frames: int = 10) -> list[dict]:
    """Per MAP heel strike (both feet, in frame order) where the absolute depth drift comes from:
    the stance heel's placement error (mm, camera frame: ``right`` along image x, ``depth``
    along the optical axis, horizontal parts of the world error) against the truth's heel at
    the truth's strike of the same foot nearest in time (within ``match_frames``; a MAP strike
    with none is skipped); from the previous MAP strike (of the other foot) the MAP
    step (heel to heel, horizontal, m) against the truth's matched step: its length, its
    direction error (deg, ccw) and the step error's depth part (mm), split into what the
    direction error gives (``from_direction``: the MAP step length times the sine of the
    direction error, projected on the depth axis) and the rest; the heel's slide (mm) from
    its strike to the next MAP strike (a stance foot should not move); and the pelvis's depth
    error (mm) at the strike. path, truth (T, J, 3) m; camera_R (3, 3) world -> camera."""
    right, depth = (np.array([camera_R[i, 0], camera_R[i, 1], 0.0]) for i in (0, 2))
    events = sorted((k, foot) for foot in ("l_heel", "r_heel") if foot in names for k in strikes[f"map_{foot}"])
    pelvis = list(names).index("pelvis")
    out: list[dict] = []
    prev = None
    for n, (k, foot) in enumerate(events):
        truth_frames = [f for f in strikes[f"truth_{foot}"] if abs(f - k) <= match_frames]
        if not truth_frames:
            continue
        kt = min(truth_frames, key=lambda f: abs(f - k))
        j = list(names).index(foot)
        heel, heel_t = path[k, j] * [1, 1, 0], truth[kt, j] * [1, 1, 0]
        err = heel - heel_t
        nxt = events[n + 1][0] if n + 1 < len(events) else path.shape[0] - 1
        row = {"frame": k, "truth_frame": kt, "foot": foot, "place_right_mm": float(1000 * err @ right),
               "place_depth_mm": float(1000 * err @ depth),
               "slide_mm": float(1000 * np.linalg.norm((path[nxt, j] - path[k, j])[:2])),
               "pelvis_depth_mm": float(1000 * (path[k, pelvis] - truth[k, pelvis]) @ camera_R[2])}
        if prev is not None and prev[2] != foot:
            step, step_t = heel - prev[0], heel_t - prev[1]
            angle = float(np.arctan2(step[1], step[0]) - np.arctan2(step_t[1], step_t[0]))
            angle = (angle + np.pi) % (2 * np.pi) - np.pi
            length_t = float(np.linalg.norm(step_t))
            turned = np.linalg.norm(step) * (np.cos(angle) * step_t + np.sin(angle) * np.cross([0, 0, 1.0], step_t)) \
                / max(length_t, 1e-9)  # the MAP step's length along the truth's direction turned by the error
            along = np.linalg.norm(step) * step_t / max(length_t, 1e-9)  # ... along the truth's direction
            row.update({"step_m": float(np.linalg.norm(step)), "truth_step_m": length_t,
                        "step_dir_err_deg": float(np.degrees(angle)),
                        "step_depth_err_mm": float(1000 * (step - step_t) @ depth),
                        "from_direction_mm": float(1000 * (turned - along) @ depth)})
        out.append(row)
        prev = (heel, heel_t, foot)
    return out


def _recording_model():
    """``pipeline.TrackerModel`` that keeps, per frame, the propagated (first observed) and
    the weighted (last observed) particle sets."""
    from problems.track.pipeline import TrackerModel

    @dataclass(frozen=True)
    class RecordingModel(TrackerModel):
        records: dict = field(default_factory=dict)

        def observe(self, frame, state):
            log_g, record = super().observe(frame, state)
            entry = self.records.setdefault(frame, {"propagated": state.joints.copy()})
            entry["weighted"] = state.joints.copy()
            entry["log_g"] = np.asarray(log_g, float).copy()
            inner = state.inner
            if hasattr(inner, "heading"):
                from problems.track.priors.state import DOF
                entry["plane"] = np.asarray(inner.heading, float).copy()
                entry["torso_up"] = np.asarray(inner.psi[:, DOF["torso_up"]], float).copy()
                entry["stance_left"] = float(np.mean(inner.stance_left))
            return log_g, record

    return RecordingModel


def image_variant(likelihood, **options):
    """The same ``likelihood_image.ImageLikelihood`` (frames, camera, body, appearance
    models) with other keyword options (e.g. ``flow_weight``): the likelihood experiments."""
    from problems.track.likelihood_image import ImageLikelihood

    keep = {key: getattr(likelihood, key) for key in IMAGE_OPTIONS}
    return ImageLikelihood(likelihood.frames, likelihood.camera, likelihood.body, likelihood.background,
                           dict(zip(likelihood.body.part_names, likelihood.foreground)), **{**keep, **options})


def run(clip_name: str, prior_name: str, n_particles: int, n_frames: int, seed: int,
        torso_coupling: float | None = None, image_options: dict | None = None, moves: int = 1,
        anneal_ess: float | None = None, phases: int = 8, start_reach_m: float | None = None,
        start_heading_deg: float | None = None) -> dict:
    """The per-frame record of the module doc (lists per key) and its means;
    ``torso_coupling``: the walkers' torso spring (1/s^2; None: the video tracker's);
    ``image_options``: keyword options of the tracking image likelihood (:func:`image_variant`);
    ``moves``, ``anneal_ess``: sweeps per annealing stage (the video cases' 1) and the N_eff
    fraction each tempering stage keeps (None: ``pipeline.ANNEALING``'s); ``phases``: gait
    phases tried by the start's phase search (``initialise.best_phase``; the tracker's 8);
    ``start_reach_m``: best_phase's ground-offset reach (m; None: ``initialise.START_REACH_M``);
    ``start_heading_deg``: the start's heading (deg ccw from world x) instead of the walking line's."""
    from problems.track.synthetic_clips import joint_errors, make_clip, observations
    from problems.track.initialise import START_REACH_M, best_phase, start_pose, start_sampler, walking_line
    from problems.track.inputs import with_part_models
    from problems.track.moves import moves_for
    from problems.track.pipeline import ANNEALING, make_prior, tracking_likelihood
    from problems.track.priors.body_pose import JOINT_NAMES
    from problems.track.resampling import resampler
    from problems.track.smc import SMCConfig, run_smc

    clip = make_clip(clip_name)
    obs = observations(clip, "video", JOINT_NAMES, seed)
    height = clip.motion.subject.height_m
    prior, extra = make_prior(prior_name, obs.fps, height, likelihood="video")
    if torso_coupling is not None and hasattr(prior, "torso_coupling"):
        prior.torso_coupling = float(torso_coupling)
    rng = np.random.default_rng(seed)
    line = walking_line(obs.ground, obs.fps)
    if start_heading_deg is not None:
        line = replace(line, heading=float(np.radians(start_heading_deg)))
    reach = START_REACH_M if start_reach_m is None else float(start_reach_m)
    guess = best_phase(prior, obs.likelihood, line, rng, phases=phases, extra=extra, reach_m=reach)
    obs = with_part_models(obs, start_pose(prior, guess, rng, extra), prior.joint_names, height)
    if image_options:
        obs = replace(obs, likelihood=image_variant(obs.likelihood, **image_options))
    frames = min(int(n_frames), obs.n_frames)
    config = SMCConfig(n_particles=n_particles, ess_fraction=0.1, scheme=resampler("systematic"), lookahead=None,
                       annealing=replace(ANNEALING, moves=moves,
                                         ess_fraction=ANNEALING.ess_fraction if anneal_ess is None else anneal_ess))
    model = _recording_model()(prior, tracking_likelihood(prior_name, obs.likelihood),
                               start_sampler(prior, obs, guess, height, extra), frames,
                               moves=moves_for(prior))
    result = run_smc(model, config, rng)
    names = list(prior.joint_names)
    truth_names = list(clip.motion.names)
    truth_all = np.asarray(clip.motion.positions, float)
    truth = truth_all[:frames][:, [truth_names.index(n) for n in names]]
    path = result.map_path.astype(float)
    absolute, relative, _ = joint_errors(path, names, truth_all, truth_names)
    true_heading = hip_heading(truth, names)
    out: dict[str, list] = {key: [] for key in (
        "map_heading_err_deg", "propagated_mean_deg", "propagated_sd_deg", "weighted_mean_deg", "weighted_sd_deg",
        "plane_err_deg", "torso_up_err_deg", "best_particle_loglik", "map_loglik", "truth_loglik", "ess",
        "fallen_fraction", "stance_left_fraction", "pelvis_err_camera_mm")}
    lik = obs.likelihood
    for k in range(frames):
        rec = model.records[k]
        h = true_heading[k]
        prop = wrapped_deg(hip_heading(rec["propagated"], names) - h)
        weighted = wrapped_deg(hip_heading(rec["weighted"], names) - h)
        out["map_heading_err_deg"].append(float(wrapped_deg(hip_heading(path[k], names) - h)))
        out["propagated_mean_deg"].append(float(prop.mean()))
        out["propagated_sd_deg"].append(float(prop.std()))
        out["weighted_mean_deg"].append(float(weighted.mean()))
        out["weighted_sd_deg"].append(float(weighted.std()))
        out["plane_err_deg"].append(float(wrapped_deg(rec["plane"] - h).mean()) if "plane" in rec else None)
        out["torso_up_err_deg"].append(float(wrapped_deg(rec["torso_up"] - h).mean()) if "torso_up" in rec else None)
        out["best_particle_loglik"].append(float(rec["log_g"].max()))
        out["ess"].append(float(result.ess[k]))
        out["fallen_fraction"].append(model.fallen_fraction.get(k))
        out["stance_left_fraction"].append(rec.get("stance_left"))
        pelvis = names.index("pelvis")
        out["pelvis_err_camera_mm"].append((1000 * obs.camera.R @ (path[k, pelvis] - truth[k, pelvis])).tolist())
        previous = None if k == 0 else np.stack([path[k - 1], truth[k - 1]])
        ll = lik.log_likelihood(k, np.stack([path[k], truth[k]]), names, previous=previous)
        out["map_loglik"].append(float(ll[0]))
        out["truth_loglik"].append(float(ll[1]))
    gap = np.array(out["truth_loglik"]) - np.array(out["best_particle_loglik"])
    heels = [names.index(n) for n in ("l_heel", "r_heel") if n in names]
    strikes = {f"{who}_{names[j]}": heel_strikes(track[:, j, 2]) for who, track in (("map", path), ("truth", truth))
               for j in heels}
    summary = {"clip": clip_name, "prior": prior_name, "particles": n_particles, "frames": frames, "seed": seed,
               "torso_coupling": getattr(prior, "torso_coupling", None), "image_options": dict(image_options or {}),
               "moves": moves,
               "anneal_ess": ANNEALING.ess_fraction if anneal_ess is None else anneal_ess, "phases": phases,
               "start_reach_m": reach, "start_heading_deg": float(np.degrees(line.heading)),
               "abs_mm": float(absolute.mean()), "rel_mm": float(relative.mean()),
               "map_heading_err_mean_deg": float(np.mean(np.abs(out["map_heading_err_deg"]))),
               "map_heading_err_max_deg": float(np.max(np.abs(out["map_heading_err_deg"]))),
               "truth_minus_best_mean": float(gap.mean()), "frames_truth_above_best": int(np.sum(gap > 0)),
               "abs_per_frame": absolute.tolist(), "rel_per_frame": relative.tolist(), "heel_strikes": strikes,
               "steps": step_split(path, truth, names, obs.camera.R, strikes)}
    return {**summary, **out}


def _print(report: dict, every: int) -> None:
    print(f"{report['clip']} {report['prior']}, {report['particles']} particles, seed {report['seed']}, "
          f"torso coupling {report['torso_coupling'] or 0:g} 1/s^2, "
          f"{report['frames']} frames: abs {report['abs_mm']:.0f} mm, rel {report['rel_mm']:.0f} mm; "
          f"MAP heading error mean {report['map_heading_err_mean_deg']:.1f} deg, max "
          f"{report['map_heading_err_max_deg']:.1f} deg; truth minus best particle log-likelihood "
          f"{report['truth_minus_best_mean']:.1f} on average, truth above the best particle on "
          f"{report['frames_truth_above_best']} of {report['frames']} frames")
    for key, frames in report["heel_strikes"].items():
        print(f"heel strikes {key}: {frames}")
    print("MAP strike (truth)  foot  placement right/depth (mm)  step m (truth)  dir err deg  step depth err mm "
          "(from direction)  slide mm  pelvis depth mm")
    for r in report["steps"]:
        step = (f"{r['step_m']:.2f} ({r['truth_step_m']:.2f}) {r['step_dir_err_deg']:6.1f} {r['step_depth_err_mm']:6.0f} "
                f"({r['from_direction_mm']:5.0f})") if "step_m" in r else " " * 33
        print(f"{r['frame']:5d} ({r['truth_frame']:3d}) {r['foot']}  {r['place_right_mm']:6.0f} {r['place_depth_mm']:6.0f}  "
              f"{step} {r['slide_mm']:6.0f} {r['pelvis_depth_mm']:6.0f}")
    print("frame  MAP  prop mean/sd  weighted mean/sd  plane  torso_up  best-particle  MAP  truth (log-lik)  abs rel (mm)"
          "  ESS  fallen")
    fmt = lambda v: "   -  " if v is None else f"{v:6.1f}"  # noqa: E731
    for k in range(report["frames"]):
        if k % every and k != report["frames"] - 1:
            continue
        print(f"{k:5d} {report['map_heading_err_deg'][k]:6.1f} {report['propagated_mean_deg'][k]:6.1f}/"
              f"{report['propagated_sd_deg'][k]:4.1f} {report['weighted_mean_deg'][k]:8.1f}/"
              f"{report['weighted_sd_deg'][k]:4.1f} {fmt(report['plane_err_deg'][k])} "
              f"{fmt(report['torso_up_err_deg'][k])} {report['best_particle_loglik'][k]:9.1f} "
              f"{report['map_loglik'][k]:7.1f} {report['truth_loglik'][k]:7.1f} "
              f"{report['abs_per_frame'][k]:6.0f} {report['rel_per_frame'][k]:4.0f} {report['ess'][k]:5.1f} "
              f"{'  -' if report['fallen_fraction'][k] is None else format(report['fallen_fraction'][k], '.2f')}")


def main(argv: Sequence[str] | None = None) -> int:
    from problems.track.pipeline import PRIORS

    p = Parser(prog="python -m problems.track.heading_check", description=__doc__.splitlines()[0])
    p.add_argument("--clip", default="walk", choices=CLIPS, help="rendered clip (default walk)")
    p.add_argument("--prior", default="anthropomorphic", choices=PRIORS, help="motion prior (default anthropomorphic)")
    p.add_argument("--particles", type=int, default=100, help="particles (default 100, as the video cases)")
    p.add_argument("--frames", type=int, default=30, help="frames tracked from the start (default 30: 1 s at 30 Hz)")
    p.add_argument("--seed", type=int, default=0, help="seed of the render and the filter (default 0)")
    p.add_argument("--torso-coupling", type=float, default=None,
                   help="walker priors: spring (1/s^2) of the torso heading towards the plane heading (0: none; "
                        "default: the video tracker's tracking_calibration.TRACKING_TORSO_COUPLING)")
    p.add_argument("--image", nargs="*", default=[], metavar="KEY=VALUE",
                   help="experiment: keyword options (numbers) of the tracking image likelihood, e.g. flow_weight=2 "
                        "(likelihood_image.ImageLikelihood; default: none = its defaults)")
    p.add_argument("--moves", type=int, default=1, help="Metropolis sweeps per annealing stage (default 1, as the "
                                                        "video cases)")
    p.add_argument("--anneal-ess", type=float, default=None,
                   help="N_eff fraction each tempering stage keeps, in (0, 1) (default: pipeline.ANNEALING's 0.5; "
                        "larger = gentler, more stages)")
    p.add_argument("--phases", type=int, default=8, help="gait phases of the start's phase search (default 8, "
                                                         "the tracker's initialise.PHASES)")
    p.add_argument("--start-reach", type=float, default=None,
                   help="m: the start's phase search scores each (stance leg, phase) candidate at its best ground "
                        "offset within +-this of the walking line's start (default initialise.START_REACH_M, 0.4; "
                        "0: at the point itself)")
    p.add_argument("--start-heading", type=float, default=None,
                   help="experiment: the start's heading (deg ccw from world x; default: the walking line's, fitted "
                        "to the first second's ground points)")
    p.add_argument("--every", type=int, default=3, help="print every n-th frame (default 3)")
    p.add_argument("--json", default=None, help="also write the per-frame record to this JSON file")
    args = p.parse_args(argv)
    bad_coupling = args.torso_coupling is not None and not args.torso_coupling >= 0
    if args.particles < 10 or args.frames < 2 or args.every < 1 or bad_coupling or args.moves < 1 or args.phases < 1:
        p.error("need --particles >= 10, --frames >= 2, --every >= 1, --torso-coupling >= 0, --moves >= 1, "
                "--phases >= 1")
    if args.anneal_ess is not None and not 0 < args.anneal_ess < 1:
        p.error(f"--anneal-ess must be in (0, 1), got {args.anneal_ess}")
    if args.start_reach is not None and not 0 <= args.start_reach <= 2:
        p.error(f"--start-reach must be in [0, 2] m, got {args.start_reach}")
    if args.torso_coupling is not None and args.prior == "kinematic":
        p.error("--torso-coupling needs a walker prior (the kinematic prior has no plane heading)")
    if args.json is not None and (problem := output_problem(args.json)):
        p.error(problem)
    try:
        image_options = {k: (int(v) if k == "stride" else float(v)) for k, v in (i.split("=", 1) for i in args.image)}
    except ValueError:
        p.error(f"--image takes KEY=NUMBER items, got {' '.join(args.image)}")
    if unknown := sorted(set(image_options) - set(IMAGE_OPTIONS)):
        p.error(f"--image: unknown option(s) {', '.join(unknown)}; choose from {', '.join(IMAGE_OPTIONS)}")
    report = run(args.clip, args.prior, args.particles, args.frames, args.seed, args.torso_coupling, image_options,
                 args.moves, args.anneal_ess, args.phases, args.start_reach, args.start_heading)
    _print(report, args.every)
    if args.json is not None:
        report["command"] = "python -m problems.track.heading_check " + " ".join(
            argv if argv is not None else sys.argv[1:])
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
