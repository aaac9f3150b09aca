"""``python -m problems.smooth.foot_compare``: the smoother with and without the
load-weighted foot terms (:mod:`problems.smooth.foot_terms`) on a short cut of a corpus clip
(issue 12 item 5's foot targets), one line of scores per run.

The case: the first ``--seconds`` of a clip written by ``python -m problems.smooth.corpus``
(noisy track, clean reference, force plates cut alike), smoothed in ONE stage at the clip's
own rate on one thread with the smoother's defaults and at most ``--iterations`` IPOPT
iterations, the foot terms as the options say. Printed: MPJPE and acceleration error (mm,
mm/frame^2), the sole-point skate, float and penetration against the estimated plane (mm,
:mod:`problems.smooth.metrics`), ground angle (deg) and offset error (mm), gravity angle
(deg), RMS root force (% of body weight), on a clip with force plates each foot's vertical
GRF correlation and stance-peak error against them, the stage's status, iterations and CPU
time, and every energy term at the result; first, on world-frame clips, the error of the smoother's
start plane (:func:`start_plane_error`), the clean clip's own sole skate, float and
penetration (:func:`clean_scores`) and the fitted soles' depth below the foot landmarks of
the track and of the clean clip (:func:`sole_depths`); after each run, the skate split by
foot and phase (:func:`skate_by_phase`: loaded points against unloaded ones near the plane).
With ``--floors`` instead: the clean clips' own foot scores under the metric (:func:`floors`,
the floor of the foot targets), no solve.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from problems.common.cli import BAD_INPUT, Parser
from problems.mocap.motion import Motion, MotionError
from problems.mocap.motion_file import read_motion
from problems.smooth import metrics, smoother
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth.foot_terms import FootTerms
from problems.smooth.ground import sole_plane
from problems.mocap.lengths import body_for

SCORES = (("mpjpe_mm", "MPJPE"), ("accel_mm", "accel"), ("skate_sole_mm", "skate"), ("float_sole_mm", "float"),
          ("penetration_sole_mm", "penetration"), ("ground_angle_deg", "ground deg"),
          ("ground_offset_mm", "offset"), ("gravity_angle_deg", "gravity deg"), ("root_force_pct", "root F %BW"))
GRF_SCORES = (("grf_corr_left", "GRF r L"), ("grf_corr_right", "GRF r R"), ("grf_peak_err_left_pct", "peak err L %"),
              ("grf_peak_err_right_pct", "peak err R %"))
"""Printed too for a clip with force plates (the OpenSim walk)."""


def cut(motion: Motion, seconds: float) -> Motion:
    """The first ``seconds`` of a corpus clip (frames 0 .. floor(seconds fps)): track,
    confidence, clean reference and force plates alike."""
    n = min(motion.n_frames, int(np.floor(seconds * motion.fps + 1e-9)) + 1)
    first = lambda a: None if a is None else np.array(np.asarray(a)[:n])  # noqa: E731
    plates = None if motion.reference_grf is None else {
        side: {k: first(v) for k, v in plate.items()} for side, plate in motion.reference_grf.items()}
    return replace(motion, positions=first(motion.positions), confidence=first(motion.confidence),
                   reference_positions=first(motion.reference_positions), reference_grf=plates)


def start_plane_error(motion: Motion) -> tuple[float, float]:
    """(angle deg, offset error mm) against ``/reference/ground`` of the smoother's START plane
    (:func:`problems.smooth.ground.sole_plane` of the 3 Hz kinematic fit), scored as
    :func:`problems.smooth.metrics.score` scores a result's plane (world-frame clips)."""
    fit = fit_motion(motion, smoothness=smoother.INIT_SMOOTHNESS_S)
    plane = sole_plane(fit.body, fit.q, np.asarray(motion.up, float), motion.fps)
    pelvis = np.asarray(motion.reference_positions)[:, motion.names.index("pelvis")]
    truth = motion.reference_ground
    return metrics.angle_deg(plane[0], truth[0]), metrics.ground_offset_error_mm(plane, truth, pelvis, pelvis)


def sole_depths(motion: Motion, clean: bool = False) -> dict[str, float]:
    """Median over frames (mm) of each foot landmark's height (heel, toe; along ``up``) above
    the mean of the body's sole points at that end of the foot (``l_heel`` etc.), in the
    3 Hz kinematic fit of the track (``clean``: of the clean reference): where the fitted
    body puts the floor under the foot landmarks. The smoother's plane sits on these soles,
    so an error in this depth is an error of the plane's offset."""
    if clean:
        motion = replace(motion, positions=np.asarray(motion.reference_positions), confidence=None)
    fit = fit_motion(motion, smoothness=smoother.INIT_SMOOTHNESS_S)
    body, q = fit.body, fit.q
    up = np.asarray(motion.up, float) / np.linalg.norm(motion.up)
    T = len(q)
    C = np.asarray(body.contact_points.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0) @ up
    P = np.asarray(body.landmarks.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0) @ up
    names = list(body.contact_point_names)
    out = {}
    for side in "lr":
        for end in ("heel", "toe"):
            points = [k for k, n in enumerate(names) if n.startswith(f"{side}_foot_{end}")]
            landmark = P[:, body.landmark_names.index(f"{side}_{end}")]
            out[f"{side}_{end}"] = 1000.0 * float(np.median(landmark - C[:, points].mean(axis=1)))
    return out


def clean_scores(motion: Motion) -> dict:
    """The clean clip's own scores (its sole points by the kinematic fit of the clean track,
    :func:`problems.smooth.metrics.clean_soles`, against the true plane), as the evaluation's
    ``clean`` row: the floor the targets are measured against (real soles roll)."""
    clean = metrics.output_of_motion(motion, clean=True)
    clean = metrics.Output(fps=clean.fps, names=clean.names, positions=clean.positions,
                           soles=metrics.clean_soles(motion)[0])
    return metrics.score(clean, motion, motion.root_relative)


def floors(motion: Motion) -> dict[str, dict[str, float]]:
    """The floor of the foot targets on a corpus clip: the CLEAN clip's own scores under the
    metric (:func:`problems.smooth.metrics.score` of its joints and of the sole points of its
    kinematic fit, :func:`problems.smooth.metrics.clean_soles`), ``"reference"`` against its
    ``/reference/ground`` and ``"own plane"`` against the plane the smoother would start from
    through the soles of that fit (:func:`problems.smooth.ground.sole_plane`), and
    ``"start plane"`` against the smoother's own start plane on the clean track (the same
    through its 3 Hz fit, ``smoother.INIT_SMOOTHNESS_S``); a plane's ground angle (deg) and
    offset error (mm) against the reference are the clean clip's inconsistency with it.
    A method that reproduced the clean clip exactly would score these, so a target below them
    is below the truth's own rolling soles / ground. World frame (a clip's global and
    relative cases share the clean clip); keys of :data:`SCORES`."""
    clean = replace(motion, positions=np.asarray(motion.reference_positions), confidence=None, root_relative=False)
    fit = fit_motion(clean)
    _, soles = metrics.body_points(fit.body, fit.q)
    up = np.asarray(motion.up, float)
    start = fit_motion(clean, smoothness=smoother.INIT_SMOOTHNESS_S)
    planes = (("reference", None), ("own plane", sole_plane(fit.body, fit.q, up, motion.fps)),
              ("start plane", sole_plane(start.body, start.q, up, motion.fps)))
    out = {}
    for label, plane in planes:
        output = metrics.Output(fps=motion.fps, names=tuple(motion.names), soles=soles, ground=plane,
                                positions=np.asarray(motion.reference_positions))
        scores = metrics.score(output, clean, False)
        out[label] = {key: float(scores[key]) for key, _ in SCORES
                      if key not in ("mpjpe_mm", "accel_mm", "root_force_pct", "gravity_angle_deg")}
    return out


def floors_table(corpus: Path, seconds: float | None = None) -> str:
    """:func:`floors` of every world-frame clip of a corpus directory (``*-global.h5``; its
    ``-relative`` case has the same clean clip), first ``seconds`` (None: whole clips), as
    printed text: one line per clip and plane."""
    lines = [f"clean clips' own foot scores (mm, deg) under the metric ({'whole clips' if seconds is None else f'first {seconds:g} s'})"]
    for path in sorted(corpus.glob("*-global.h5")):
        motion = read_motion(path)
        if seconds is not None:
            motion = cut(motion, seconds)
        clip = path.name[: -len("-global.h5")]
        for label, scores in floors(motion).items():
            lines.append(f"{clip} (global and relative) vs {label}: "
                         + ", ".join(f"{text} {scores[key]:.2f}" for key, text in SCORES if key in scores))
    return "\n".join(lines)


LOADED_SHARE = 0.2
"""A foot whose vertical GRF is at least this share of body weight counts as loaded."""


def skate_by_phase(feet: Mapping[str, np.ndarray], grf: Mapping[str, np.ndarray], plane: tuple[np.ndarray, float],
                   mass_kg: float) -> dict[str, dict[str, float]]:
    """The sole skate of :func:`problems.smooth.metrics.foot_skate_mm` split by foot and phase.
    ``feet``: side ("left", "right") -> that foot's sole points (T, P, 3) m at 30 Hz; ``grf``:
    side -> its force (T, 3) N at the same frames (NaN: no force, as the smoother's last two
    frames; counts as not loaded). A pair of frames (k, k+1) of a point within 2 cm of the
    plane at both counts for the metric; it is LOADED when the foot's mean force along the
    plane normal over the two frames is at least ``LOADED_SHARE`` of the body weight
    (a loaded sole should not slide), UNLOADED otherwise (rolling, touch-down, lift-off, or
    held near the plane in a flight). Per side: mean slide (mm per frame) and pairs of each
    phase; ``"all"``: the metric itself ("mm"), its pairs, and the part of it the unloaded
    pairs make ("unloaded_part_mm": their summed slide over all pairs)."""
    n = np.asarray(plane[0], dtype=np.float64)
    weight = mass_kg * metrics.G
    out: dict[str, dict[str, float]] = {}
    total, pairs, unloaded_sum = 0.0, 0, 0.0
    for side, points in feet.items():
        p = np.asarray(points, dtype=np.float64)
        h = metrics.heights(p, plane)
        step = np.diff(p, axis=0)
        slide = 1000.0 * np.linalg.norm(step - (step @ n)[..., None] * n, axis=-1)        # (T-1, P) mm
        near = (h[:-1] <= metrics.CONTACT_HEIGHT_M) & (h[1:] <= metrics.CONTACT_HEIGHT_M)
        fz = np.asarray(grf[side], dtype=np.float64) @ n
        loaded = np.nan_to_num(0.5 * (fz[:-1] + fz[1:]), nan=0.0) >= LOADED_SHARE * weight
        phase = {}
        for name, mask in (("loaded", near & loaded[:, None]), ("unloaded", near & ~loaded[:, None])):
            phase[f"{name}_mm"] = float(slide[mask].mean()) if mask.any() else math.nan
            phase[f"{name}_pairs"] = int(mask.sum())
        out[side] = phase
        total += float(slide[near].sum())
        pairs += int(near.sum())
        unloaded_sum += float(slide[near & ~loaded[:, None]].sum())
    out["all"] = {"mm": total / pairs if pairs else math.nan, "pairs": pairs,
                  "unloaded_part_mm": unloaded_sum / pairs if pairs else math.nan}
    return out


def result_skate_by_phase(result, motion: Motion) -> dict[str, dict[str, float]] | None:
    """:func:`skate_by_phase` of a smoother result on ``motion`` (its sole points and
    per-foot GRF read at 30 Hz, as the skate metric reads them); None when the result's
    body is not ``motion``'s (:func:`problems.smooth.metrics.result_soles`)."""
    soles = metrics.result_soles(result, motion)
    if soles is None:
        return None
    segments = [s for s in body_for(motion).contact_point_segments if s in metrics.SOLE_SEGMENTS]
    t30 = np.arange(0.0, result.t[-1] + metrics.TIME_TOL_S, 1.0 / metrics.SKATE_RATE_HZ)
    soles = metrics.sample(soles, result.fps, t30)
    feet = {side: soles[:, [k for k, s in enumerate(segments) if s == seg]]
            for side, seg in (("left", "l_foot"), ("right", "r_foot"))}
    grf = {side: metrics.sample(result.grf[side], result.fps, t30) for side in feet}
    return skate_by_phase(feet, grf, (result.ground_normal, result.ground_offset), result.mass_kg)


def phase_line(split: dict[str, dict[str, float]]) -> str:
    """One printed line of :func:`skate_by_phase`'s numbers."""
    a = split["all"]
    sides = "; ".join(f"{side} loaded {split[side]['loaded_mm']:.1f} mm ({split[side]['loaded_pairs']} pairs), "
                      f"unloaded {split[side]['unloaded_mm']:.1f} ({split[side]['unloaded_pairs']})"
                      for side in ("left", "right"))
    return (f"  skate by phase (GRF >= {LOADED_SHARE:g} BW = loaded): {sides}; of the {a['mm']:.2f} mm "
            f"({a['pairs']} pairs) the unloaded pairs make {a['unloaded_part_mm']:.2f}")


def run(motion: Motion, foot: FootTerms | None, iterations: int) -> tuple[dict, object, float]:
    """(scores, result, CPU seconds) of one stage at the clip's rate on one thread."""
    options = smoother.SmoothOptions(rate_hz=motion.fps, max_iterations=iterations, threads=1)
    options = replace(options, contact=replace(options.contact, foot=foot))
    start = time.process_time()
    result = smoother.smooth_motion(motion, options)
    cpu = time.process_time() - start
    return metrics.score(metrics.output_of_result(result, motion), motion, motion.root_relative), result, cpu


def line(name: str, label: str, scores: dict, result, cpu: float) -> str:
    """One printed line of :func:`run`'s numbers."""
    stage = result.stages[-1]
    shown = SCORES + tuple(item for item in GRF_SCORES if item[0] in scores)
    return (f"{name} [{label}]: " + ", ".join(f"{text} {scores[key]:.2f}" for key, text in shown)
            + f" | {stage.solver_status}, {stage.iterations} its, {cpu:.0f} s CPU | energy "
            + ", ".join(f"{k} {v:.4g}" for k, v in result.energy.items()))


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m problems.smooth.foot_compare", description=__doc__.splitlines()[0])
    p.add_argument("--corpus", required=True, type=Path, help="directory of python -m problems.smooth.corpus")
    p.add_argument("--clip", help="corpus clip name, e.g. deepmimic_walk-global (needed unless --floors)")
    p.add_argument("--seconds", type=float, default=None,
                   help="length of the cut, s (default 1; with --floors: the whole clips)")
    p.add_argument("--floors", action="store_true",
                   help="print the clean clips' own foot scores under the metric (floors) for every clip of "
                        "--corpus against its reference ground, its sole plane and the smoother's start plane, "
                        "and solve nothing")
    p.add_argument("--iterations", type=int, default=60, help="IPOPT iterations (default %(default)s)")
    p.add_argument("--slide", type=float, default=FootTerms().sigma_slide,
                   help="sigma_slide of the foot terms at 30 Hz, m/s (default %(default)s)")
    p.add_argument("--height", type=float, default=FootTerms().sigma_height,
                   help="sigma_height of the foot terms at 30 Hz, m (default %(default)s)")
    p.add_argument("--share-floor", type=float, default=None,
                   help="FootTerms.share_floor (default: none, the residuals weighed by the load share itself)")
    p.add_argument("--dforce", type=float, default=FootTerms().sigma_dforce,
                   help="FootTerms.sigma_dforce, the feet's force smoothness at 30 Hz, m/s^2 per frame per kg of "
                        "body mass (default %(default)s; 0: off)")
    p.add_argument("--compare", action="store_true", help="also run without the foot terms (same cut)")
    args = p.parse_args(argv)
    if args.floors:
        if not (args.seconds is None or args.seconds > 0) or not args.corpus.is_dir():
            print("error: need --seconds > 0 and an existing --corpus directory", file=sys.stderr)
            return BAD_INPUT
        try:
            print(floors_table(args.corpus, args.seconds), flush=True)
        except (MotionError, OSError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return BAD_INPUT
        return 0
    if args.clip is None:
        print("error: need --clip (or --floors)", file=sys.stderr)
        return BAD_INPUT
    args.seconds = 1.0 if args.seconds is None else args.seconds
    if not (args.seconds > 0 and args.iterations >= 1 and args.slide > 0 and args.height > 0
            and (args.share_floor is None or args.share_floor > 0) and args.dforce >= 0):
        print("error: need --seconds > 0, --iterations >= 1, --slide > 0, --height > 0, --share-floor > 0, "
              "--dforce >= 0", file=sys.stderr)
        return BAD_INPUT
    path = args.corpus / f"{args.clip}.h5"
    try:
        motion = read_motion(path)
    except (MotionError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return BAD_INPUT
    if motion.reference_positions is None:
        print(f"error: {path}: no clean reference (/reference/joints/positions): not a corpus clip", file=sys.stderr)
        return BAD_INPUT
    motion = cut(motion, args.seconds)
    if motion.reference_ground is not None and not motion.root_relative:
        angle, offset = start_plane_error(motion)
        truth = clean_scores(motion)
        depth = lambda d: ", ".join(f"{k} {v:.1f}" for k, v in d.items())  # noqa: E731
        print(f"{args.clip}: start plane {angle:.2f} deg off, offset error {offset:.1f} mm; the clean clip's own "
              f"sole skate {truth['skate_sole_mm']:.2f}, float {truth['float_sole_mm']:.2f}, "
              f"penetration {truth['penetration_sole_mm']:.2f} mm (true plane); foot landmarks above the fitted "
              f"soles (mm): track {depth(sole_depths(motion))}; clean {depth(sole_depths(motion, clean=True))}",
              flush=True)
    floor = "" if args.share_floor is None else f", share floor {args.share_floor:g}"
    dforce = args.dforce if args.dforce > 0 else None
    variants = [(f"foot terms slide {args.slide:g} m/s, height {args.height:g} m{floor}, force smoothness "
                 + (f"{dforce:g} m/s^2" if dforce else "off"),
                 FootTerms(args.slide, args.height, args.share_floor, dforce))]
    if args.compare:
        variants.insert(0, ("no foot terms", None))
    for label, foot in variants:
        scores, result, cpu = run(motion, foot, args.iterations)
        print(line(args.clip, label, scores, result, cpu), flush=True)
        split = result_skate_by_phase(result, motion)
        if split is not None:
            print(phase_line(split), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
