"""Alternatives to the gate that chooses the tilt prior's centre (issue 15, item 5), measured.

``python -m problems.contact.prior_study --out results/contact/prior_study.json``

The estimate (``problems.contact.uncertainty``) centres the tilt prior on the plane of the
resting support points only when that plane is determined and tilted from ``up`` beyond
its systematic error on level clips (3 deg), else on ``up``. Two alternatives, on the
clips where that choice matters (the level shared jump and OpenSim walk, the 8 deg and
-5 deg built jumps), from the contact data of ``problems.contact.estimation.run`` (after
its rest refit, ``problems.contact.rest_ground``):

* ``gaussian``: one Gaussian prior, the product of N(up, s_up^2) and the support plane
  N(m_s, s_s^2 + SYSTEMATIC_DEG^2) in the tilt angles (``combine``), for s_up in
  ``UP_STDS_DEG``; the estimate with that prior and its plane error (deg);
* ``foot_offsets``: the support points' plane with one height offset per foot estimated
  with it (Gaussian prior of std s_o on each offset, ``plane_with_foot_offsets``), for
  s_o in ``OFFSET_STDS_M``; the plane's error per tilt angle (deg) and the offsets (mm).

Per clip also the estimate's own plane error (the gate) and the support plane's.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.common.cli import fail
from problems.contact.data import ContactData, horizontal_axes, tilt_angles
from problems.contact.studies import read_study_clip, study_arguments
from problems.contact.support_plane import _select, support_plane

CLIPS = ("deepmimic_jump", "opensim_gait2354_walk", "built_jump_tilted", "built_jump_tilted_b")
SYSTEMATIC_DEG = 2.1
"""deg: the support plane's error on the level shared jump, the largest of the shared clips
(``support_plane_study``: 2.06-2.10 deg; the level built run's is 2.34 deg, a larger
systematic would only weigh the support plane less)."""
UP_STDS_DEG = (1.0, 2.0, 3.0)
OFFSET_STDS_M = (0.002, 0.005, 0.01, 0.02)
FEET = ("l_foot", "r_foot")


def combine(centre: np.ndarray, std_deg: float, up_std_deg: float) -> tuple[np.ndarray, float]:
    """Centre (rad, tilt angles) and std (deg) of the product of N(0, up_std^2) and
    N(centre, std^2 + SYSTEMATIC_DEG^2), isotropic in the two tilt angles."""
    support = math.radians(std_deg) ** 2 + math.radians(SYSTEMATIC_DEG) ** 2
    up = math.radians(up_std_deg) ** 2
    precision = 1.0 / support + 1.0 / up
    return np.asarray(centre, float) / support / precision, math.degrees(math.sqrt(1.0 / precision))


def plane_with_foot_offsets(data: ContactData, names: Sequence[str], offset_std: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit normal of the support points' plane fitted with one height offset per foot
    (heights along ``up`` = tilt terms + common offset + the foot's offset, least squares
    weighted by the support plane's RMS residual, offsets with a zero-mean Gaussian prior
    of ``offset_std`` m), and the offsets (m, per ``FEET``)."""
    plane = support_plane(data)
    chosen = _select(data, plane.normal)
    frame, column = np.nonzero(chosen)
    points = data.points[frame, column]
    foot = np.array([next((i for i, f in enumerate(FEET) if names[c].startswith(f)), -1) for c in column])
    up = np.asarray(data.up, float) / np.linalg.norm(data.up)
    e1, e2 = horizontal_axes(up)
    design = np.column_stack([points @ e1, points @ e2, np.ones(len(points)), *[(foot == i) for i in range(len(FEET))]])
    sigma = max(plane.rms_m, 1e-4)
    rows = np.vstack([design / sigma, np.hstack([np.zeros((len(FEET), 3)), np.eye(len(FEET)) / offset_std])])
    rhs = np.concatenate([points @ up / sigma, np.zeros(len(FEET))])
    solution = np.linalg.lstsq(rows, rhs, rcond=None)[0]
    normal = up - solution[0] * e1 - solution[1] * e2
    return normal / np.linalg.norm(normal), solution[3:]


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(min(1.0, abs(float(a @ b)))))


def study(name: str, data_dir: Path, fitted: dict) -> dict:
    """The numbers of the module docstring for one clip."""
    from problems.contact.estimation import run
    from problems.contact.fit import estimate
    from problems.contact.kinematics import contact_data
    from problems.contact.uncertainty import laplace, tilt_penalty

    motion = read_study_clip(name, data_dir, fitted)
    truth = np.asarray(motion.reference_ground[0], float)
    result = run(motion, progress=False)
    body = result.fit.body
    data = contact_data(body, result.kinematics, motion.up).frames(~result.excluded)
    names = [body.contact_point_names[k] for k in data.point_index]
    free = estimate(data)
    spread = laplace(data, free)
    plane = support_plane(data)
    centre = np.array(tilt_angles(plane.normal, data.up))
    out = {"gate_error_deg": _angle(result.estimate.environment.normal, truth),
           "gate_prior_centre": result.uncertainty.prior_centre,
           "support_error_deg": _angle(plane.normal, truth), "support_from_up_deg": _angle(plane.normal, data.up),
           "support_tilt_std_deg": plane.tilt_std_deg, "gaussian": {}, "foot_offsets": {}}
    for up_std in UP_STDS_DEG:
        prior_centre, prior_std = combine(centre, plane.tilt_std_deg, up_std)
        est = estimate(data, tilt_penalty=tilt_penalty(spread, data.n_frames, prior_std),
                       tilt_centre=tuple(float(x) for x in prior_centre))
        out["gaussian"][f"{up_std:g}"] = {"prior_from_up_deg": math.degrees(float(np.linalg.norm(prior_centre))),
                                         "prior_std_deg": prior_std,
                                         "error_deg": _angle(est.environment.normal, truth)}
    true_ab = np.degrees(tilt_angles(truth, data.up))
    for offset_std in OFFSET_STDS_M:
        normal, offsets = plane_with_foot_offsets(data, names, offset_std)
        error = np.degrees(tilt_angles(normal, data.up)) - true_ab
        out["foot_offsets"][f"{1000 * offset_std:g}"] = {"error_deg": _angle(normal, truth),
                                                         "error_a_deg": float(error[0]), "error_b_deg": float(error[1]),
                                                         "offsets_mm": (1000 * offsets).tolist()}
    return out


def main(argv: Sequence[str] | None = None) -> int:
    from problems.mocap.motion import MotionError

    args = study_arguments("python -m problems.contact.prior_study",
                           "Alternatives to the tilt prior's gate (one Gaussian of up and the support plane; "
                           "per-foot height offsets in the support plane) against the reference ground (deg, mm).",
                           CLIPS, argv)
    report, fitted = {}, {}
    for name in args.only or CLIPS:
        try:
            report[name] = row = study(name, args.data, fitted)
        except (MotionError, ValueError, OSError) as exc:
            fail(str(exc))
        print(f"{name:24s} gate {row['gate_error_deg']:.2f} ({row['gate_prior_centre'] or 'free'}), support "
              f"{row['support_error_deg']:.2f}; gaussian " + ", ".join(
                  f"up {k}: {v['error_deg']:.2f}" for k, v in row["gaussian"].items()) + "; foot offsets " + ", ".join(
                  f"{k} mm: {v['error_deg']:.2f}" for k, v in row["foot_offsets"].items()))
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
