"""Validation of the contact estimation against measured data (issue items 5c, 5d).

``python -m problems.contact_validation --out results/contact`` runs ``problems.contact``
on the shared motion files and scores each estimate:

* every file: the estimated ground against ``/reference/ground`` (angle between normals,
  height difference of the two planes under the subject's mean pelvis position), the
  fraction of the root force the contact law explains (and the reported forces,
  ``reported_explained_fraction``), the Laplace standard deviations (``uncertainty``), the mean force normal to the ground
  over the frames in units of body weight;
* the most any pushing contact could explain (``pushing_contact_bound``): an upper bound
  on the explained fraction that holds for every contact law, to tell a model's limits
  from the data's, and the mean normal force of that best contact (body weights, over the
  estimated frames);
* impulse-momentum (``impulse_momentum``): the mean force normal to the ground the motion
  needs (root force without contact; over consecutive frames m g + m (v_end - v_start) /
  duration), the reported forces' and the law's, in body weights, over all frames and over
  the estimated ones;
* files with ``/reference/grf`` (force plates): per foot, the Pearson correlation of the
  estimated and measured vertical force and the ratio of their stance peaks; the ratio of
  the mean total vertical forces.

Beside the shared files it builds the clips with a known ground reaction of
``problems.contact.built_clips`` (running with force plates, flight-heavy jumps on a tilted
ground, a jump with too few contact frames) and scores them against their truth as well
(``truth``). Writes, per clip, ``DIR/NAME/contact.h5`` and the figures (the built clips
also ``DIR/NAME/motion.h5``), and ``DIR/validation.json`` with every number and the
pass/fail of each criterion of the issue.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from dynamics.gravity import STANDARD_GRAVITY
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail
from problems.contact import built_clips
from problems.contact.estimation import IMPULSE, SMOOTHING_HZ, ContactResult, run, summary, write_result
from problems.mocap.motion import MotionError
from problems.mocap.motion_file import read_motion, write_motion

SHARED = Path(__file__).resolve().parents[2].parent / "shared" / "data"  # shared/ beside the repository
FILES = ("opensim_gait2354_walk", "deepmimic_walk", "deepmimic_run", "deepmimic_jump")
CRITERIA = {
    "opensim_gait2354_walk": {"grf_correlation_min": 0.9, "peak_ratio_error_max": 0.2, "mean_vertical_ratio_error_max": 0.05,
                              "ground_height_error_max_m": 0.03, "normal_error_max_deg": 2.0,
                              "grf_rms_error_max_bw": 0.10, "swing_mean_max_bw": 0.03},
    "deepmimic_walk": {"explained_fraction_min": 0.85, "normal_error_max_deg": 2.0, "mean_vertical_bw_error_max": 0.05},
    "deepmimic_run": {"explained_fraction_min": 0.85, "normal_error_max_deg": 2.0, "mean_vertical_bw_error_max": 0.05},
    "deepmimic_jump": {"normal_error_max_deg": 1.0},
}
"""Issue 4's criteria, with issue 15's targets: per-foot correlation 0.9 (was 0.8), RMS error
10 % and swing-phase mean 3 % of body weight on the OpenSim walk, the jump's plane within 1 deg.
The run's explained fraction 0.85 is above what any pushing contact can explain on it
(``pushing_contact_bound`` 0.828: its flight frames need a pull); kept as the issue states it
and reported failing rather than restated against the bound, because the law's 0.594 would
fail that too (0.72 of the bound, ``explained_fraction_of_bound``; 0.95 of it would be 0.787)."""


def _both_feet(out: dict, test) -> bool:
    return all(test(out["force_plates"][side]) for side in ("left", "right"))


CHECKS = {
    "grf_correlation_min": lambda out, bound: _both_feet(out, lambda s: s["correlation"] >= bound),
    "peak_ratio_error_max": lambda out, bound: _both_feet(out, lambda s: abs(s["peak_ratio"] - 1) <= bound),
    "grf_rms_error_max_bw": lambda out, bound: _both_feet(out, lambda s: s["rms_error_bw"] <= bound),
    "swing_mean_max_bw": lambda out, bound: _both_feet(out, lambda s: s["swing_mean_bw"] <= bound),
    "mean_vertical_ratio_error_max": lambda out, bound: abs(out["force_plates"]["mean_vertical_ratio"] - 1) <= bound,
    "ground_height_error_max_m": lambda out, bound: abs(out["ground_height_error_m"]) <= bound,
    "normal_error_max_deg": lambda out, bound: out["normal_error_deg"] <= bound,
    "explained_fraction_min": lambda out, bound: out["explained_fraction"] >= bound,
    "mean_vertical_bw_error_max": lambda out, bound: abs(out["mean_vertical_bw"] - 1) <= bound,
}
"""How each criterion of ``CRITERIA`` is decided from the numbers of ``score``."""


def ground_errors(result: ContactResult) -> dict:
    """Angle between estimated and reference normals (deg) and the height difference of
    the planes under the mean pelvis position (m, along the reference normal)."""
    env = result.estimate.environment
    normal, offset = result.motion.reference_ground
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    angle = float(np.degrees(np.arccos(np.clip(env.normal @ normal, -1.0, 1.0))))
    x = np.nanmean(result.kinematics.q[:, :3], axis=0)
    # points of each plane below x along the reference normal
    on_reference = x - (x @ normal - offset) * normal
    on_estimate = x - (x @ env.normal - env.offset) / (env.normal @ normal) * normal
    return {"normal_error_deg": angle, "ground_height_error_m": float((on_estimate - on_reference) @ normal)}


PUSHING_REACH_M = 0.10
"""A contact point farther than this above the estimated plane carries no force (the
thesis law's distance gate is 6e-6 there)."""


def pushing_contact_bound(result: ContactResult, reach: float = PUSHING_REACH_M) -> tuple[float, float]:
    """The best conceivable contact that only pushes, over the estimated frames: the
    fraction 1 - sum |r| / sum |f_root without contact| of the root force it explains, and
    its mean force normal to the plane in body weights.

    It supplies the whole needed force while some contact point is within ``reach`` of
    the estimated plane and that force pushes away from it (any size, any tangential
    part), only the tangential part where it would have to pull, nothing while no point
    is near. Torques are ignored, so no contact model that only pushes can explain a
    larger fraction of the root force; its mean normal force is what explaining that
    much would push on average over the same frames."""
    env, kin, body = result.estimate.environment, result.kinematics, result.fit.body
    used = ~result.excluded
    needed = result.forces.root_force_no_contact[used]
    points = np.asarray(body.contact_points.map(len(kin.q))(kin.q.T)).reshape(3, -1, len(kin.q), order="F")
    heights = np.einsum("i,ipt->tp", env.normal, points)[used] - env.offset
    near = np.min(heights, axis=1) <= reach
    normal_part = needed @ env.normal
    left = np.where(near, np.maximum(-normal_part, 0.0), np.linalg.norm(needed, axis=1))
    pushed = np.where(near, np.maximum(normal_part, 0.0), 0.0)
    explained = float(1.0 - left.sum() / np.linalg.norm(needed, axis=1).sum())
    return explained, float(np.mean(pushed) / (body.total_mass * STANDARD_GRAVITY))


SWING_MAX_N = 1.0
"""A foot is in swing where its plate reads below this (N)."""


def _foot_scores(estimated: np.ndarray, measured: np.ndarray, weight: float) -> dict:
    """Correlation, stance-peak ratio, RMS error (body weights) and swing-phase mean (body
    weights, over the frames where the plate reads < ``SWING_MAX_N``) of one vertical force."""
    swing = measured < SWING_MAX_N
    return {"correlation": float(np.corrcoef(estimated, measured)[0, 1]),
            "peak_ratio": float(np.max(estimated) / np.max(measured)),
            "peak_estimated_n": float(np.max(estimated)), "peak_measured_n": float(np.max(measured)),
            "rms_error_bw": float(np.sqrt(np.mean((estimated - measured) ** 2)) / weight),
            "swing_mean_bw": float(np.mean(estimated[swing]) / weight) if swing.any() else float("nan")}


def force_plate_scores(result: ContactResult) -> dict:
    """Per foot: correlation, stance-peak ratio, RMS error and swing-phase mean of the
    vertical force (the reported forces, and the law's own as ``law``); the ratio of the
    mean total vertical forces; and how well the force the motion needs without contact
    (root force, the whole-body Newton-Euler balance) follows the plates' total
    (``needed_total``): the bound the kinematics set on any contact model."""
    motion, f, frames = result.motion, result.forces, result.kinematics.frames
    up = np.asarray(result.motion.reference_ground[0] if motion.reference_ground else motion.up, float)
    weight = result.fit.body.total_mass * STANDARD_GRAVITY
    scores, total_est, total_ref, total_law = {}, 0.0, 0.0, 0.0
    ok = np.all([np.isfinite(motion.reference_grf[s]["force"][frames] @ up) for s in ("left", "right")], axis=0)
    for side in ("left", "right"):
        measured = (motion.reference_grf[side]["force"][frames] @ up)[ok]
        estimated = (f.foot_force[side] @ up)[ok]
        law = (f.law_foot_force[side] @ up)[ok]
        scores[side] = {**_foot_scores(estimated, measured, weight), "law": _foot_scores(law, measured, weight)}
        total_est, total_ref, total_law = total_est + estimated, total_ref + measured, total_law + law
    needed = (f.root_force_no_contact @ up)[ok]
    scores["mean_vertical_estimated_n"] = float(np.mean(total_est))
    scores["mean_vertical_measured_n"] = float(np.mean(total_ref))
    scores["mean_vertical_ratio"] = float(np.mean(total_est) / np.mean(total_ref))
    scores["law_mean_vertical_ratio"] = float(np.mean(total_law) / np.mean(total_ref))
    scores["total_correlation"] = float(np.corrcoef(total_est, total_ref)[0, 1])
    scores["law_total_correlation"] = float(np.corrcoef(total_law, total_ref)[0, 1])
    scores["needed_total_correlation"] = float(np.corrcoef(needed, total_ref)[0, 1])
    scores["needed_total_rms_error_bw"] = float(np.sqrt(np.mean((needed - total_ref) ** 2)) / weight)
    return scores


def score(name: str, result: ContactResult) -> dict:
    """Every number and, for each criterion of ``CRITERIA[name]``, whether it holds."""
    env = result.estimate.environment
    weight = result.fit.body.total_mass * STANDARD_GRAVITY
    vertical = sum(result.forces.foot_force[s] for s in ("left", "right")) @ env.normal
    bound, bound_vertical = pushing_contact_bound(result)
    used = ~result.excluded
    law_vertical = sum(result.forces.law_foot_force[s] for s in ("left", "right")) @ env.normal
    needed = result.forces.root_force_no_contact @ env.normal
    impulse = {"needed_mean_bw": float(np.mean(needed) / weight), "reported_mean_bw": float(np.mean(vertical) / weight),
               "law_mean_bw": float(np.mean(law_vertical) / weight),
               "needed_mean_bw_estimated_frames": float(np.mean(needed[used]) / weight),
               "reported_mean_bw_estimated_frames": float(np.mean(vertical[used]) / weight),
               "law_mean_bw_estimated_frames": float(np.mean(law_vertical[used]) / weight)}
    out = {"status": result.status, "solver_status": result.estimate.status, "iterations": result.estimate.iterations,
           "estimate_s": result.estimate.wall_time, "explained_fraction": result.explained_fraction,
           "normal": env.normal.tolist(), "offset_m": env.offset, "kN": env.kN, "dN": env.dN, "dT": env.dT,
           "pushing_contact_bound": bound, "pushing_contact_bound_mean_vertical_bw": bound_vertical,
           "explained_fraction_of_bound": result.explained_fraction / bound if bound > 0 else float("nan"),
           "mean_vertical_bw": float(np.mean(vertical) / weight), "fit_rms_m": result.fit.rms,
           "fit_joint_rms_m": dict(result.fit.joint_rms), "frames": int(len(result.kinematics.frames)),
           "uncertainty": result.uncertainty.as_dict(), "impulse_momentum": impulse,
           "reported_explained_fraction": float(
               1.0 - np.linalg.norm(result.forces.root_force[used], axis=1).sum()
               / np.linalg.norm(result.forces.root_force_no_contact[used], axis=1).sum())}
    if result.motion.reference_ground is not None:
        out.update(ground_errors(result))
    if result.motion.reference_grf is not None:
        out["force_plates"] = force_plate_scores(result)
    if "total_force_n" in result.motion.reference_attrs:
        out["truth"] = built_clips.truth_scores(result)
    criteria = {**CRITERIA, **built_clips.CRITERIA}.get(name, {})
    checks = {key: {**CHECKS, **built_clips.CHECKS}[key](out, bound) for key, bound in criteria.items()}
    out["criteria"] = {k: {"bound": criteria[k], "holds": v} for k, v in checks.items()}
    return out


def parser() -> Parser:
    p = Parser(prog="python -m problems.contact_validation",
               description="Run problems.contact on the shared motion files and score each estimate against "
                           "the reference ground and force plates (criteria of issue 4); writes DIR/validation.json.",
               epilog="example: python -m problems.contact_validation --out results/contact")
    p.add_argument("--out", type=Path, default=Path("results/contact"),
                   help="output directory; its validation.json is updated after every clip (clips not run are kept)")
    p.add_argument("--data", type=Path, default=SHARED, help=f"directory of the motion files (default {SHARED})")
    p.add_argument("--only", choices=FILES + tuple(built_clips.BUILT), action="append",
                   help="validate only this file or built clip (repeatable)")
    p.add_argument("--impulse", action=argparse.BooleanOptionalAction, default=IMPULSE,
                   help="constrain the law's mean vertical force to the clip's impulse-momentum balance "
                        f"(default {'on' if IMPULSE else 'off'}, as problems.contact)")
    p.add_argument("--smoothing-hz", type=float, default=SMOOTHING_HZ, metavar="HZ",
                   help=f"half-power frequency of the pose smoothing (default {SMOOTHING_HZ:g} Hz, as problems.contact)")
    return p


def _previous(path: Path) -> dict:
    """The clips of an earlier ``validation.json`` in the output directory (``{}`` if none
    or unreadable): a run updates the clips it validates and keeps the others."""
    try:
        previous = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return previous if isinstance(previous, dict) else {}


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not (np.isfinite(args.smoothing_hz) and args.smoothing_hz > 0):
        fail(f"--smoothing-hz must be a positive number of Hz, got {args.smoothing_hz}")
    report = _previous(args.out / "validation.json")
    fitted: dict = {}  # the built clips' source fits, shared between the clips built from one source
    for name in args.only or FILES + tuple(built_clips.BUILT):
        path = args.data / f"{name}.h5"
        try:
            if name in built_clips.BUILT:
                print(f"== building {name}", file=sys.stderr)
                motion = built_clips.build(name, args.data, fitted)
                path = args.out / name / "motion.h5"
                path.parent.mkdir(parents=True, exist_ok=True)
                write_motion(path, motion)
            else:
                motion = read_motion(path)
        except (MotionError, ValueError) as exc:
            fail(str(exc))
        print(f"== {name}", file=sys.stderr)
        result = run(motion, smoothing_hz=args.smoothing_hz, impulse=args.impulse)
        write_result(args.out / name / "contact.h5", result, str(path))
        from problems.contact.plots import write_plots

        write_plots(args.out / name, result)
        print(summary(result), file=sys.stderr)
        report[name] = score(name, result)
        held = report[name]["criteria"]
        print(f"   any pushing contact could explain at most {100 * report[name]['pushing_contact_bound']:.1f} % "
              f"(pushing {report[name]['pushing_contact_bound_mean_vertical_bw']:.3f} body weights on average)",
              file=sys.stderr)
        print("   criteria: " + (", ".join(f"{k} {'ok' if v['holds'] else 'FAILS'}" for k, v in held.items()) or "none"),
              file=sys.stderr)
        with atomic_path(args.out / "validation.json") as tmp:  # after every clip: a cut-short run keeps what it did
            tmp.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out / 'validation.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
