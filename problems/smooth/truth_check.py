"""``python -m problems.smooth.truth_check --case NAME``: where the smoother's error comes from
on one corpus case (issue 12 items 4-5: why it can end worse than its own start).

The case: the corpus clip ``NAME`` (:mod:`problems.smooth.corpus`, seed 0) cut to its first
``--seconds`` (the same corruption as the corpus clip's first frames), smoothed in ONE stage
at its data rate (``--iterations``, ``--threads``; default options otherwise, ``--weight
NAME=VALUE`` replaces a number of the default weights: how a weight moves the result). Printed:

* MPJPE (mm) and acceleration error (mm/frame^2) against the clean clip of the input, the
  smoother's start (its 3 Hz kinematic fit), the result and the Butterworth baseline;
* per joint group (pelvis/trunk/head, arms, hips/knees, feet): acceleration error, mean
  |acceleration| (clean, start, result) and MPJPE (start, result): where jerk and error go;
* the acceleration error by frequency band and the share of the input's acceleration noise
  kept (:mod:`problems.smooth.accel_diagnosis`) of the start, the result and Butterworth;
* every energy term of that stage at the start (start poses, initial environment), at the
  result (its poses and environment) and at the clean motion (the kinematic fit of the clean
  clip on the smoother's body, the file's true ground, gravity along its normal): an energy
  whose clean motion costs far more than the result cannot lead the solver to the truth;
  and the change of each term when the result's poses are low-passed in time by 25, 50 and
  100 % (:func:`problems.smooth.accel_diagnosis.lowpass_poses`, same environment): the terms
  that rise hold the result's zig-zag in place.

With ``--scores`` only the corpus metrics (:func:`problems.smooth.metrics.score`, as in the
evaluation's tables) of the start, the result and each baseline on the cut are printed, and the
maximum-likelihood scale of the input's error under the data term's own Student-t form
(:func:`noise_scale_ml`): what a ``--weight`` does to MPJPE, acceleration, float, skate and root force.

One-stage runs take about a minute of CPU per second of clip (31 frames, 60 iterations).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from typing import Mapping, Sequence

import numpy as np

from problems.common.cli import Parser, name_values
from problems.contact.data import tilt_angles
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.lengths import estimate_lengths
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth.accel_diagnosis import GROUPS, acceleration, band_rms_mm, lowpass_poses, noise_pass_through
from problems.smooth.baselines import BASELINES
from problems.smooth.case_solve import default_options
from problems.smooth.corpus import CLEAN_CLIPS, DATA_DIR, VARIANTS, build_clip
from problems.smooth.ground import sole_plane
from problems.smooth.metrics import accel_error_mm, body_points, mpjpe_mm

LOWPASS_AMOUNTS = (0.25, 0.5, 1.0)
"""How far the result's poses are moved toward their [1, 2, 1] / 4 average for the energy probe."""


def first_seconds(motion: Motion, seconds: float) -> Motion:
    """The first ``seconds`` of a motion (frames 0 .. round(seconds fps)), with its clean clip
    and its force plates."""
    n = min(motion.n_frames, int(round(seconds * motion.fps)) + 1)
    cut = {"positions": np.array(motion.positions[:n])}
    for name in ("confidence", "reference_positions"):
        value = getattr(motion, name)
        if value is not None:
            cut[name] = np.array(value[:n])
    if motion.reference_grf is not None:
        cut["reference_grf"] = {side: {key: np.array(a[:n]) for key, a in plate.items()}
                                for side, plate in motion.reference_grf.items()}
    return replace(motion, **cut)


def group_lines(names: Sequence[str], clean: np.ndarray, start: np.ndarray, result: np.ndarray,
                baseline: np.ndarray) -> list[str]:
    """One line per :data:`GROUPS` entry: acceleration error of start, result and baseline
    (mm/frame^2), mean |acceleration| of clean, start and result, MPJPE of start and result
    (mm); all arrays (T, J, 3) m at the clean clip's frames, joints in ``names`` order."""
    lines = []
    for group, joints in GROUPS.items():
        k = [names.index(j) for j in joints if j in names]
        if not k:
            continue
        err = {lab: accel_error_mm(p[:, k], clean[:, k]) for lab, p in
               (("start", start), ("result", result), ("butterworth", baseline))}
        size = {lab: 1000.0 * float(np.nanmean(np.linalg.norm(acceleration(p[:, k]), axis=-1)))
                for lab, p in (("clean", clean), ("start", start), ("result", result))}
        lines.append(f"  {group:18s} accel error start {err['start']:6.2f} result {err['result']:6.2f} "
                     f"butterworth {err['butterworth']:6.2f} | mean |accel| clean {size['clean']:6.2f} "
                     f"start {size['start']:6.2f} result {size['result']:6.2f} | MPJPE start "
                     f"{mpjpe_mm(start[:, k], clean[:, k]):5.1f} result {mpjpe_mm(result[:, k], clean[:, k]):5.1f}")
    return lines


def _joints(body, q: np.ndarray, names: Sequence[str]) -> np.ndarray:
    landmarks, _ = body_points(body, q)
    return landmarks[:, [body.landmark_names.index(n) for n in names]]


def noise_scale_ml(motion: Motion, student_n: float) -> float:
    """m: the maximum-likelihood scale sigma of the input's error (observed points minus the
    clean clip's, pelvis-relative on pelvis-relative tracks) under the data term's density
    (6.22)/(6.23), a 3-D Student-t with ``student_n`` degrees of freedom:
    argmin over sigma of sum 3 log sigma + (n + 3) / 2 log(1 + r^2 / (n sigma^2))."""
    from scipy.optimize import minimize_scalar
    p, c = np.asarray(motion.positions, float), np.asarray(motion.reference_positions, float)
    if motion.root_relative:
        c = c - c[:, list(motion.names).index("pelvis")][:, None]
    r2 = np.sum((p - c) ** 2, axis=-1)
    r2 = r2[np.isfinite(r2)]
    if r2.size == 0:
        raise ValueError("no observed point to estimate the noise from")
    n = float(student_n)

    def nll(log_sigma: float) -> float:
        return float(np.sum(3.0 * log_sigma + (n + 3) / 2 * np.log1p(r2 / (n * math.exp(2 * log_sigma)))))
    return float(math.exp(minimize_scalar(nll, bounds=(math.log(1e-4), math.log(1.0)), method="bounded").x))


def scores(case: str, seconds: float, iterations: int, threads: int, seed: int = 0,
           weights: Mapping[str, float] | None = None) -> list[str]:
    """The ``--scores`` lines of the module docstring for corpus case ``case``."""
    from problems.smooth import smoother
    from problems.smooth.evaluation import METHODS, evaluate_clip, reference_rows

    clean_name, _, variant = case.rpartition("-")
    clip = build_clip(read_motion(DATA_DIR / f"{clean_name}.h5"), clean_name, variant, seed)
    clip = replace(clip, motion=first_seconds(clip.motion, seconds))
    options = default_options(clip.motion.fps, iterations, threads, weights)
    runs = []

    def run(motion: Motion):
        result = smoother.smooth_motion(motion, options)
        runs.append(result)
        return result
    rows = reference_rows(clip) + evaluate_clip(clip, METHODS, run)[0]
    lines = [f"{case}, first {seconds:g} s ({clip.motion.n_frames} frames at {clip.motion.fps:g} Hz)"
             + "".join(f", {k} = {v:g}" for k, v in (weights or {}).items()) + ": ML noise scale of the input "
             f"(Student-t n = {options.weights.student_n:g}) {1000 * noise_scale_ml(clip.motion, options.weights.student_n):.2f} mm"]
    if runs:
        lines.append("smoother stages: " + ", ".join(f"{s.rate_hz:g} Hz {s.solver_status} {s.iterations} its"
                                                      for s in runs[0].stages) + f"; status {runs[0].status}")
    for row in rows:
        if row["method"] in ("input", "clean"):
            continue
        lines.append(f"  {row['method']:15s} MPJPE {row['mpjpe_mm']:6.2f}  accel {row['accel_mm']:6.2f}  float soles/markers "
                     f"{row.get('float_sole_mm', math.nan):6.2f} / {row.get('float_mm', math.nan):6.2f}  skate soles/markers "
                     f"{row.get('skate_sole_mm', math.nan):6.2f} / {row.get('skate_mm', math.nan):6.2f}  "
                     f"root F {row.get('root_force_pct', math.nan):5.2f} % BW  ground {row.get('ground_angle_deg', math.nan):5.2f} deg "
                     f"/ {row.get('ground_offset_mm', math.nan):6.1f} mm")
    return lines


def report(case: str, seconds: float, iterations: int, threads: int, seed: int = 0,
           weights: Mapping[str, float] | None = None) -> list[str]:
    """The lines of the module docstring for corpus case ``case`` (e.g. deepmimic_run-global);
    ``weights``: see :func:`default_options`."""
    from problems.smooth import smoother
    from problems.smooth.resample import observations_at, stage_times
    from problems.smooth.stage import Stage

    clean_name, _, variant = case.rpartition("-")
    clip = build_clip(read_motion(DATA_DIR / f"{clean_name}.h5"), clean_name, variant, seed)
    m = first_seconds(clip.motion, seconds)
    names, C = list(m.names), np.asarray(m.reference_positions)
    options = default_options(m.fps, iterations, threads, weights)
    begin = time.perf_counter()
    result = smoother.smooth_motion(m, options)
    lines = [f"{case}, first {seconds:g} s ({m.n_frames} frames at {m.fps:g} Hz)"
             + "".join(f", {k} = {v:g}" for k, v in (weights or {}).items()) + ", one stage: "
             f"{result.stages[-1].solver_status}, {result.iterations} iterations, "
             f"{time.perf_counter() - begin:.1f} s; status {result.status}"]
    R = np.asarray(result.joints)[:, [list(result.joint_names).index(n) for n in names]]
    fit = fit_motion(m, smoothness=smoother.INIT_SMOOTHNESS_S)
    S = _joints(fit.body, fit.q, names)
    B = np.asarray(BASELINES["butterworth"](m).positions)
    scores = [(lab, mpjpe_mm(p, C), accel_error_mm(p, C)) for lab, p in
              (("input", np.asarray(m.positions)), ("start", S), ("result", R), ("butterworth", B))]
    lines.append("MPJPE mm / accel error mm/frame^2: " + ", ".join(f"{lab} {a:.1f} / {b:.2f}" for lab, a, b in scores))
    lines += group_lines(names, C, S, R, B)
    lines.append("acceleration error by band (RMS mm/frame^2) | share of the input's acceleration noise kept:")
    for lab, pos in (("start", S), ("result", R), ("butterworth", B)):
        bands = "  ".join(f"{lo:g}-{hi:g} Hz {rms:6.2f}" for lo, hi, rms in band_rms_mm(pos, C, m.fps))
        lines.append(f"  {lab:11s} {bands} | {noise_pass_through(pos, C, np.asarray(m.positions)):5.2f}")
    # energies of the stage at the start, the result and the clean motion
    clean_fit = fit_motion(replace(m, positions=C, confidence=None, root_relative=False), estimate_lengths(m))
    weights = np.where(m.present, m.confidence, 0.0)
    if fit.rejected is not None:
        weights = np.where(fit.rejected, 0.0, weights)
    t = stage_times((m.n_frames - 1) / m.fps, m.fps)
    up = np.asarray(m.up, float)
    tilts = tilt_angles(sole_plane(fit.body, fit.q, up, m.fps)[0], up)      # the smoother's tilt-prior centre
    stage = Stage(fit.body, m.names, m.up, len(t), m.fps, options.weights, m.root_relative, options.contact,
                  options.contact_segments, threads=threads, tilt_prior=tilts)
    y, w = observations_at(m.positions, weights, m.fps, t)
    p = stage.parameters(y, w, fit.q)
    theta0, _, _ = smoother.initial_environment(stage, fit.q, up, options.contact_segments, options.contact)
    a, b = tilt_angles(np.asarray(m.reference_ground[0], float), up)
    ra, rb = tilt_angles(np.asarray(result.ground_normal, float), up)
    ga, gb = tilt_angles(-np.asarray(result.gravity_direction, float), up)
    thetas = {"start": (fit.q, theta0),
              "result": (result.q, np.array([ra, rb, result.ground_offset, ga, gb, *theta0[5:]])),
              "clean motion": (clean_fit.q, np.array([a, b, float(m.reference_ground[1]), a, b, *theta0[5:]]))}
    for label, (q, theta) in thetas.items():
        e = stage.terms(stage.pack(q, theta), p)
        lines.append(f"  energy at the {label:12s} {sum(e.values()):10.4g}: "
                     + ", ".join(f"{k} {v:.4g}" for k, v in e.items()))
    q, theta = thetas["result"]
    e0 = stage.terms(stage.pack(q, theta), p)
    for amount in LOWPASS_AMOUNTS:
        e = stage.terms(stage.pack(lowpass_poses(q, fit.body.quaternion_offsets, amount), theta), p)
        lines.append(f"  result low-passed x{amount:g}: energy {sum(e.values()):.4g}, change per term "
                     + ", ".join(f"{k} {e[k] - e0[k]:+.4g}" for k in e0 if abs(e[k] - e0[k]) > 1e-3))
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    cases = [f"{c}-{v}" for c in CLEAN_CLIPS for v in VARIANTS]
    parser = Parser(prog="python -m problems.smooth.truth_check", description=__doc__.splitlines()[0])
    parser.add_argument("--case", required=True, choices=cases, help="corpus case (clip-variant)")
    parser.add_argument("--seconds", type=float, default=1.0, help="first seconds of the case (default %(default)s)")
    parser.add_argument("--iterations", type=int, default=60, help="IPOPT iterations of the stage (default %(default)s)")
    parser.add_argument("--threads", type=int, default=1, help="the smoother's Hessian threads (default %(default)s)")
    parser.add_argument("--weight", action="append", metavar="NAME=VALUE",
                        help="replace a number of the smoother's default Weights, given at 30 Hz in their units "
                             "(e.g. sigma_e=0.03 m, sigma_rtau=0.1 N m/kg, sigma_rf=0.5 m/s^2); repeatable")
    parser.add_argument("--scores", action="store_true",
                        help="print only the corpus metrics of the start, the result and the baselines on the cut "
                             "and the input's maximum-likelihood noise scale (no energy probes)")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.seconds) and args.seconds > 0) or args.iterations < 1 or args.threads < 1:
        parser.error("need --seconds > 0, --iterations >= 1 and --threads >= 1")
    try:
        weights = name_values(args.weight, "--weight")
        default_options(30.0, args.iterations, args.threads, weights)
    except ValueError as exc:
        parser.error(str(exc))
    for line in (scores if args.scores else report)(args.case, args.seconds, args.iterations, args.threads,
                                                    weights=weights):
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
