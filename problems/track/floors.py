"""Error floors of the tracker (issue 13 item 6): ``python -m problems.track.floors --out results/track/floors``.

(a) Representation floor: the 3D truth of each evaluation clip fitted frame by frame by the
    tracker's body (``pose_fit3d.fit_frames``, least squares on the kinematic prior's 18
    DOFs within their limits), with the segment lengths the tracker uses (de Leva fractions
    of the true stature) and with segment lengths fitted to the clip
    (``pose_fit3d.fit_dimensions``): the mean joint error no filter with this body can beat,
    and how much of it is proportions.
(b) Oracle-initialised filters on the walk's keypoint render: particles started at the
    fitted truth of frame 0 (kinematic prior: the fitted DOFs of frames 0 and 1, so also
    the velocities; walker prior: ``initial_from_pose`` of the true frame-0 joints), once
    with the plain bootstrap update at the old 16 px and once with the annealed update
    (``pipeline.ANNEALING``) at 4 px: what remains is filter and prior failure, not start
    (the filter's own MAP path: no ``map_refine``).

Errors (mm) are the evaluation's (``synthetic_clips.joint_errors``: HumanEva mean over the
common joints, absolute and pelvis-relative), of the MAP path and of the posterior mean.
Everything goes to ``floors.json`` (written atomically) and is printed.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import Parser, output_dir_problem
from problems.track.likelihood_keypoints import KeypointLikelihood
from problems.track.pipeline import ANNEALING, make_prior, track, tracking_likelihood
from problems.track.pose_fit3d import fit_dimensions, fit_frames, psi_from_params
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions
from problems.track.priors.similarity import leg_length
from problems.track.priors.state import KinematicState
from problems.track.resampling import resampler
from problems.track.smc import SMCConfig
from problems.track.synthetic_clips import joint_errors, make_clip, observations

CLIP_NAMES = ("walk", "opensim_walk", "turning_walk")


def representation_floor(name: str) -> dict:
    """(a) for one clip: mean errors (mm) of the per-frame fits, fixed and fitted lengths."""
    motion = make_clip(name).motion
    truth = np.asarray(motion.positions)
    dims = BodyDimensions.for_leg_length(leg_length(motion.subject.height_m))
    out = {"clip": name, "stature_m": motion.subject.height_m}
    for key, fit in (("tracker_lengths", fit_frames(truth, motion.names, dims)),
                     ("fitted_lengths", fit_dimensions(truth, motion.names, dims, rounds=2, frames=slice(None, None, 3)))):
        absolute, relative, common = joint_errors(fit.joints, JOINT_NAMES, truth, motion.names)
        per_joint = np.nanmean(np.linalg.norm(
            fit.joints[:, [JOINT_NAMES.index(n) for n in common]] - truth[:, [motion.names.index(n) for n in common]],
            axis=-1), axis=0) * 1000
        out[key] = {"abs_mm": float(absolute.mean()), "rel_mm": float(relative.mean()),
                    "per_joint_mm": dict(zip(common, np.round(per_joint, 1).tolist()))}
    return out


def oracle_sampler(prior_name: str, prior, truth: np.ndarray, names: Sequence[str], fps: float, height_m: float):
    """``initial_state(n, rng)`` at the fitted truth of frame 0 (module doc, (b))."""
    if prior_name == "kinematic":
        fit = fit_frames(truth[:2], names, BodyDimensions.for_leg_length(leg_length(height_m)))
        p0, p1 = fit.params
        psi0, psi1 = psi_from_params(p0)[0], psi_from_params(p1)[0]

        def kinematic(n: int, rng: np.random.Generator) -> KinematicState:
            tile = lambda v: np.tile(v, (n, 1))  # noqa: E731
            return KinematicState(tile(p0[:3]), tile(2 * p0[:3] - p1[:3]), tile(p0[6:8]), tile(2 * p0[6:8] - p1[6:8]),
                                  tile(psi0), tile(2 * psi0 - psi1))
        return kinematic
    pelvis = truth[:, list(names).index("pelvis")]
    speed = float(np.clip(np.linalg.norm(pelvis[int(fps), :2] - pelvis[0, :2]) * 3.6, 3.0, 7.0))
    return lambda n, rng: prior.initial_from_pose(truth[0], names, n, rng, speed_kmh=speed, step_length=0.41 * height_m)


def oracle_filter(prior_name: str, annealed: bool, sigma_px: float, n_particles: int, seed: int = 0) -> dict:
    """(b) on the walk's keypoint render: errors (mm), N_eff and status of one run."""
    clip = make_clip("walk")
    motion = clip.motion
    truth = np.asarray(motion.positions)
    kp, camera = observations(clip, "keypoints", JOINT_NAMES, seed).likelihood.views[0]
    likelihood = tracking_likelihood(prior_name, KeypointLikelihood([(kp, camera)], sigma_px=sigma_px))
    height = motion.subject.height_m
    prior, _ = make_prior(prior_name, motion.fps, height)
    config = SMCConfig(n_particles=n_particles, ess_fraction=0.1, scheme=resampler("systematic"),
                       annealing=ANNEALING if annealed else None)
    result = track(prior, likelihood, oracle_sampler(prior_name, prior, truth, motion.names, motion.fps, height),
                   config, np.random.default_rng(seed), prior_name, refine=False)  # the filter alone
    absolute, relative, _ = joint_errors(result.joints, result.names, truth, motion.names)
    mean_abs, mean_rel, _ = joint_errors(result.mean_joints, result.names, truth, motion.names)
    return {"prior": prior_name, "update": "annealed" if annealed else "bootstrap", "keypoint_sigma_px": sigma_px,
            "particles": n_particles, "abs_mm": float(absolute.mean()), "rel_mm": float(relative.mean()),
            "first_second_rel_mm": float(relative[:int(motion.fps)].mean()),
            "frame0_abs_mm": float(absolute[0]), "frame0_rel_mm": float(relative[0]),
            "posterior_mean_abs_mm": float(mean_abs.mean()), "posterior_mean_rel_mm": float(mean_rel.mean()),
            "ess_median": float(np.median(result.smc.ess)), "status": result.status, "lost_at_frame": result.lost_at,
            "seconds": result.seconds}


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m problems.track.floors", description="Representation floor and oracle-started "
                                                                   "filters of the tracker (mm).")
    p.add_argument("--out", required=True, help="output directory (floors.json)")
    p.add_argument("--particles", type=int, default=500, help="particles of the oracle filters (default 500)")
    p.add_argument("--seed", type=int, default=0, help="seed of the render and the filters")
    args = p.parse_args(argv)
    if args.particles < 10:
        p.error("--particles must be >= 10")
    if problem := output_dir_problem(args.out):
        p.error(problem)
    report = {"command": "python -m problems.track.floors " + " ".join(argv if argv is not None else
                                                                        __import__("sys").argv[1:]),
              "representation": [], "oracle": []}
    for name in CLIP_NAMES:
        report["representation"].append(representation_floor(name))
        r = report["representation"][-1]
        print(f"(a) {name}: tracker lengths abs {r['tracker_lengths']['abs_mm']:.1f} rel "
              f"{r['tracker_lengths']['rel_mm']:.1f} mm; fitted lengths abs {r['fitted_lengths']['abs_mm']:.1f} "
              f"rel {r['fitted_lengths']['rel_mm']:.1f} mm", flush=True)
    for prior_name in ("kinematic", "anthropomorphic"):
        for annealed, sigma in ((False, 16.0), (True, 4.0)):
            report["oracle"].append(oracle_filter(prior_name, annealed, sigma, args.particles, args.seed))
            o = report["oracle"][-1]
            print(f"(b) {prior_name} {o['update']} {sigma:g} px: abs {o['abs_mm']:.0f} rel {o['rel_mm']:.0f} mm "
                  f"(first second rel {o['first_second_rel_mm']:.0f}), N_eff median {o['ess_median']:.0f}, "
                  f"{o['status']}", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "floors.json") as tmp:
        tmp.write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
