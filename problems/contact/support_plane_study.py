"""Why the plane of the resting support points is tilted on level clips, and whether another
choice of sole points removes it (issue 15, item 5: the -5 deg built jump).

``python -m problems.contact.support_plane_study --out results/contact/support_plane_study.json``

For every shared clip with a reference ground and every built clip
(``problems.contact.built_clips``) the poses are fitted as ``problems.contact`` fits them
(6 Hz smoothing, centred differences) and the support plane
(``problems.contact.support_plane``) is computed from five choices of sole points:

* ``corners``: the body's four sole corners per foot (what the estimator uses);
* ``midline``: the midpoints of the medial/lateral corner pairs, i.e. points on the foot's
  long axis only. The landmarks of a foot (ankle, heel, ball, toe) all lie in its sagittal
  plane, so its roll about the long axis is seen only through the ankle's sideways position
  (lever ~7 cm, the ankle height) and is weakly determined; the midline drops it (one
  foot's midline points are on a line: the plane needs both feet among the support points);
* ``toe_tips``: the toe corners moved to the toe tip along the sole (the lowest point of a
  foot whose heel is lifted, push-off);
* ``lowest_per_foot``: of the ``corners`` support points, only the lowest per foot and frame
  (a tilted sole touches with its lowest point);
* ``stance_centroids``: one point per foot and stance (runs of support frames), the mean of
  its lowest-per-frame points, weighted by its frames: the plane through the stances.

Per clip and choice: the angle to the reference ground (deg), the tilt from the file's
``up`` (deg), the error per tilt angle (a about the first horizontal axis = x for up = z,
i.e. roll across a motion along x; b about the second, pitch along x; deg), and for
``corners`` the mean height of each foot's support points above the reference ground (mm);
the tilt std (deg) where the choice states one. ``corners_rest_refit``: the ``corners``
plane after the body is fitted again with the feet's rest geometry measured against the
first ``corners`` plane (``problems.contact.rest_ground``, what ``problems.contact`` does
when the law's fit needs the tilt prior), and ``rest_refit_foot_mm``: the foot's heights
(ankle, heel, toe, mtp above the sole, mm) of the first fit and of the refit.
``file_feet``: the attitude of each foot in the file itself at rest (``foot_attitudes``:
frames where the file's ankle moves slower than ``REST_SPEED`` and the lower of its heel
and toe is within ``REST_HEIGHT_M`` of the reference ground): the range of its roll (the
foot's leftward axis, normal to the plane of heel, toe and mtp, above the ground; positive:
left edge up) and pitch (heel-toe line above the ground; positive: toe up), deg, and the
ankle's largest distance from that plane (mm; the DeepMimic feet's heel, toe and mtp span
the foot box's mid-plane, which holds the ankle).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from dynamics.body3d.skeleton import FOOT_HEEL_X, FOOT_MTP_X, FOOT_TOE_X
from problems.common.atomic import atomic_path
from problems.common.cli import fail
from problems.contact import built_clips
from problems.contact.data import ContactData, tilt_angles
from problems.contact.studies import read_study_clip, study_arguments
from problems.contact.support_plane import _select, support_plane

CLIPS = ("deepmimic_jump", "opensim_gait2354_walk", "deepmimic_walk", "deepmimic_run") + tuple(built_clips.BUILT)
CHOICES = ("corners", "midline", "toe_tips", "lowest_per_foot", "stance_centroids")
FEET = ("l_foot", "r_foot")
STANCE_GAP = 3
"""Frames: support frames of one foot further apart than this belong to different stances."""


def _foot_point(data: ContactData, names: Sequence[str], a: str, b: str,
                weight: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity (T, 3) of (1 - weight) point a + weight point b."""
    i, j = names.index(a), names.index(b)
    mix = lambda x: (1.0 - weight) * x[:, i] + weight * x[:, j]  # noqa: E731
    return mix(data.points), mix(data.velocities)


def sole_points(data: ContactData, names: Sequence[str], choice: str) -> ContactData:
    """``data`` with the feet's contact points replaced by the ``midline`` or ``toe_tips`` points
    (module docstring); other points unchanged. Feet with a corner missing are left out."""
    others = [k for k, n in enumerate(names) if not n.startswith(FEET)]
    points, velocities = [data.points[:, others]], [data.velocities[:, others]]
    toe_corner = 0.5 * (FOOT_MTP_X + FOOT_TOE_X)
    to_tip = (FOOT_TOE_X - FOOT_HEEL_X) / (toe_corner - FOOT_HEEL_X)  # along heel -> toe corner
    for foot in FEET:
        corners = [f"{foot}_{end}_{side}" for end in ("heel", "toe") for side in ("medial", "lateral")]
        if not all(c in names for c in corners):
            continue
        if choice == "midline":
            pairs = [(f"{foot}_{end}_medial", f"{foot}_{end}_lateral", 0.5) for end in ("heel", "toe")]
        else:
            pairs = [(f"{foot}_heel_{side}", f"{foot}_heel_{side}", 0.0) for side in ("medial", "lateral")]
            pairs += [(f"{foot}_heel_{side}", f"{foot}_toe_{side}", to_tip) for side in ("medial", "lateral")]
        for a, b, w in pairs:
            p, v = _foot_point(data, list(names), a, b, w)
            points.append(p[:, None])
            velocities.append(v[:, None])
    return dataclasses.replace(data, points=np.concatenate(points, 1), velocities=np.concatenate(velocities, 1))


def _plane(points: np.ndarray, weights: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Unit normal (towards ``up``) of the weighted total-least-squares plane of ``points``."""
    centre = (weights[:, None] * points).sum(0) / weights.sum()
    _, _, vt = np.linalg.svd(np.sqrt(weights)[:, None] * (points - centre), full_matrices=False)
    return vt[2] if vt[2] @ up > 0 else -vt[2]


def reduced_plane(data: ContactData, names: Sequence[str], choice: str) -> tuple[np.ndarray, float] | None:
    """Normal of the ``lowest_per_foot`` or ``stance_centroids`` plane, from the support points
    of the ``corners`` plane, and for ``lowest_per_foot`` its tilt std (deg) as
    ``support_plane`` states it (RMS residual / (spread along the weakest in-plane axis x
    sqrt(support frames))), NaN for the stances (None if fewer than 3 points or stances)."""
    normal = support_plane(data).normal
    chosen = _select(data, normal)
    heights = np.where(chosen, data.points @ normal, np.inf)
    up = np.asarray(data.up, float) / np.linalg.norm(data.up)
    points, weights = [], []
    for foot in FEET:
        cols = np.array([k for k, n in enumerate(names) if n.startswith(foot)], int)
        if len(cols) == 0:
            continue
        frames = np.flatnonzero(np.isfinite(heights[:, cols].min(axis=1)))
        lowest = data.points[frames, cols[np.argmin(heights[frames][:, cols], axis=1)]]
        if choice == "lowest_per_foot":
            points.extend(lowest)
            weights.extend([1.0] * len(lowest))
            continue
        for run in np.split(np.arange(len(frames)), np.flatnonzero(np.diff(frames) > STANCE_GAP) + 1):
            if len(run):
                points.append(lowest[run].mean(axis=0))
                weights.append(float(len(run)))
    if len(points) < 3:
        return None
    points, weights = np.array(points), np.array(weights)
    fitted = _plane(points, weights, up)
    if choice != "lowest_per_foot":
        return fitted, math.nan
    centred = points - points.mean(axis=0)
    span = np.linalg.svd(centred, compute_uv=False)[1] / math.sqrt(len(points))
    rms = math.sqrt(float(np.mean((centred @ fitted) ** 2)))
    frames = int(chosen.any(axis=1).sum())
    return fitted, math.degrees(rms / (span * math.sqrt(frames))) if span > 0 else math.inf


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(a @ b)) / float(np.linalg.norm(a) * np.linalg.norm(b)))))


def study(data: ContactData, names: Sequence[str], ground: tuple[np.ndarray, float]) -> dict:
    """The numbers of the module docstring for one clip's contact data."""
    truth, offset = np.asarray(ground[0], float), float(ground[1])
    up = np.asarray(data.up, float) / np.linalg.norm(data.up)
    out: dict = {}
    for choice in CHOICES:
        std = None
        if choice in ("corners", "midline", "toe_tips"):
            plane = support_plane(data if choice == "corners" else sole_points(data, names, choice))
            normal, std = plane.normal, plane.tilt_std_deg
        else:
            reduced = reduced_plane(data, names, choice)
            if reduced is None:
                out[choice] = None
                continue
            normal, std = reduced
        error_ab = np.degrees(np.subtract(tilt_angles(normal, up), tilt_angles(truth, up)))
        out[choice] = {"error_deg": _angle(normal, truth), "from_up_deg": _angle(normal, up),
                       "error_a_deg": float(error_ab[0]), "error_b_deg": float(error_ab[1]),
                       "tilt_std_deg": None if std is None or not math.isfinite(std) else float(std)}
    chosen = _select(data, support_plane(data).normal)
    heights = data.points @ truth - offset
    out["corners_foot_heights_mm"] = {
        foot: float(1000 * heights[:, cols][chosen[:, cols]].mean()) if chosen[:, cols].any() else None
        for foot in FEET for cols in [np.array([k for k, n in enumerate(names) if n.startswith(foot)], int)]}
    return out


FOOT_HEIGHTS = ("ankle_height", "heel_height", "toe_height", "mtp_height")
REST_HEIGHT_M = 0.03
"""m: a foot of the file rests while the lower of its heel and toe is this close to the ground (and its ankle slow)."""


def foot_attitudes(motion, ground: tuple[np.ndarray, float]) -> dict:
    """side -> roll and pitch ranges (deg) and the ankle's distance from the heel-toe-mtp
    plane (mm) of the file's resting feet (module docstring); None for a side without them."""
    from problems.contact.support_plane import REST_SPEED

    normal = np.asarray(ground[0], float) / np.linalg.norm(ground[0])
    out = {}
    for side in "lr":
        names = [f"{side}_{n}" for n in ("heel", "toe", "mtp", "ankle")]
        if not all(n in motion.names for n in names):
            out[side] = None
            continue
        heel, toe, mtp, ankle = (motion.positions[:, motion.names.index(n)] for n in names)
        speed = np.linalg.norm(np.gradient(ankle, axis=0), axis=1) * motion.fps
        low = np.minimum(heel @ normal, toe @ normal) - float(ground[1])
        rest = (speed < REST_SPEED) & (low < REST_HEIGHT_M) & np.all(np.isfinite(np.hstack([heel, toe, mtp, ankle])), axis=1)
        if not rest.any():
            out[side] = None
            continue
        along = toe[rest] - heel[rest]
        along /= np.linalg.norm(along, axis=1, keepdims=True)
        left = -np.cross(along, mtp[rest] - heel[rest])
        left /= np.linalg.norm(left, axis=1, keepdims=True)
        roll, pitch = np.degrees(np.arcsin(left @ normal)), np.degrees(np.arcsin(along @ normal))
        off_plane = np.abs(np.einsum("ij,ij->i", ankle[rest] - heel[rest], left))
        out[side] = {"frames": int(rest.sum()), "roll_deg": [float(roll.min()), float(roll.max())],
                     "pitch_deg": [float(pitch.min()), float(pitch.max())],
                     "ankle_off_plane_mm": float(1000 * off_plane.max())}
    return out


def clip_data(name: str, data_dir: Path, fitted: dict, rest_normal: np.ndarray | None = None,
              feet: dict | None = None) -> tuple[ContactData, list[str], tuple[np.ndarray, float]]:
    """Contact data of a shared or built clip as ``problems.contact.estimation.run`` makes it,
    the names of its contact points, and its reference ground; with ``rest_normal`` the
    lengths' rest rule is taken against that normal (``problems.contact.rest_ground``).
    ``feet``, if given, receives the fitted foot heights (``FOOT_HEIGHTS``, m) and the file's
    foot attitudes (``foot_attitudes``, key "file")."""
    from problems.contact.estimation import SMOOTHING_HZ, smoothness_for
    from problems.contact.kinematics import contact_data, kinematics
    from problems.contact.rest_ground import rest_lengths
    from problems.mocap.kinematic_fit import fit_motion
    from problems.mocap.lengths import estimate_lengths

    motion = read_study_clip(name, data_dir, fitted)
    lengths = estimate_lengths(motion) if rest_normal is None else rest_lengths(motion, rest_normal)
    if feet is not None:
        feet.update({key: lengths.get(key, 0.0) for key in FOOT_HEIGHTS}, file=foot_attitudes(motion, motion.reference_ground))
    fit = fit_motion(motion, lengths, smoothness=smoothness_for(SMOOTHING_HZ), progress=False)
    data = contact_data(fit.body, kinematics(fit.body, fit.q, motion.fps), motion.up)
    return data, [fit.body.contact_point_names[k] for k in data.point_index], motion.reference_ground


def main(argv: Sequence[str] | None = None) -> int:
    from problems.mocap.motion import MotionError

    args = study_arguments("python -m problems.contact.support_plane_study",
                           "Support plane of the resting sole points from five choices of sole points, against "
                           "the reference ground of each shared and built clip (angles in deg, heights in mm).",
                           CLIPS, argv)
    report, fitted = {}, {}
    for name in args.only or CLIPS:
        try:
            first_feet, refit_feet = {}, {}
            data, names, ground = clip_data(name, args.data, fitted, feet=first_feet)
            report[name] = study(data, names, ground)
            refit = clip_data(name, args.data, fitted, support_plane(data).normal, feet=refit_feet)
        except (MotionError, ValueError, OSError) as exc:
            fail(str(exc))
        report[name]["corners_rest_refit"] = study(*refit)["corners"]
        report[name]["file_feet"] = first_feet.pop("file")
        refit_feet.pop("file")
        report[name]["rest_refit_foot_mm"] = {"first": {k: 1000 * v for k, v in first_feet.items()},
                                              "refit": {k: 1000 * v for k, v in refit_feet.items()}}
        row = report[name]
        print(f"{name:26s} " + "  ".join(f"{c} {row[c]['error_deg']:.2f}" if row[c] else f"{c} -"
                                         for c in (*CHOICES, "corners_rest_refit")))
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
