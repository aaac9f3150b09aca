"""The clips with a known ground reaction that ``python -m problems.contact_validation``
builds beside the shared ones (issue 15, item 5), their criteria, and their scores
against the truth.

* ``built_run_plates``: the DeepMimic run made Newtonian at 60 Hz with exact per-foot
  force plates (``problems.contact.synthetic_running``): running targets, mean vertical
  within 5 %, per-foot r >= 0.85, stance peaks within 15 %;
* ``built_jump_tilted``, ``built_jump_tilted_b``: the DeepMimic jump made Newtonian on a
  ground tilted 8 deg (12 contact frames each side of the flight, flight 54 % of the
  clip) and -5 deg (8 frames, flight 66 %) (``problems.contact.synthetic_flight``):
  flight-heavy targets, plane within 3 deg, and the estimate's mean vertical force within
  10 % of m g of the truth's, which is m g + m (v_end - v_start) / duration over the
  frames scored (impulse-momentum, exact in these clips); on the 8 deg clip that is
  0.98 m g and the mean is also held within 10 % of m g itself, while the -5 deg clip
  starts in the push-off and ends in the landing, so its truth is 0.76 m g, and a mean
  within 10 % of m g itself, which the truth misses by 0.24 m g, is not a criterion there;
* ``built_jump_few_contacts``: the tilted jump with 3 contact frames each side (flight
  82 %): the estimate must say the clip does not determine the ground and fall back on
  ``up`` (``plane_prior`` with ``prior_centre`` "up").

Every clip is seeded (noise seed 0) and rebuilt from the shared sources on each run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dynamics.gravity import STANDARD_GRAVITY
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion

BUILT = {
    "built_run_plates": ("deepmimic_run", {}),
    "built_jump_tilted": ("deepmimic_jump", {"contact_frames": 12, "tilt_deg": 8.0}),
    "built_jump_tilted_b": ("deepmimic_jump", {"contact_frames": 8, "tilt_deg": -5.0}),
    "built_jump_few_contacts": ("deepmimic_jump", {"contact_frames": 3, "tilt_deg": 8.0}),
}
"""name -> (shared source file, keyword arguments of its builder)."""
CRITERIA = {
    "built_run_plates": {"mean_vertical_ratio_error_max": 0.05, "grf_correlation_min": 0.85,
                         "peak_ratio_error_max": 0.15},
    "built_jump_tilted": {"normal_error_max_deg": 3.0, "mean_vertical_bw_error_max": 0.10,
                          "true_mean_vertical_error_max_bw": 0.10},
    "built_jump_tilted_b": {"normal_error_max_deg": 3.0, "true_mean_vertical_error_max_bw": 0.10},
    "built_jump_few_contacts": {"falls_back_on_up": True},
}
CHECKS = {
    "true_mean_vertical_error_max_bw": lambda out, bound: abs(out["truth"]["estimated_mean_vertical_bw"]
                                                               - out["truth"]["mean_vertical_bw"]) <= bound,
    "falls_back_on_up": lambda out, bound: (out["uncertainty"]["plane_prior"]
                                            and out["uncertainty"]["prior_centre"] == "up") == bound,
}


def build(name: str, data: Path, fitted: dict | None = None) -> Motion:
    """The built clip ``name`` from the shared sources in ``data``; ``fitted`` (source name
    -> (body, poses)) keeps each source's kinematic fit for the next clip built from it."""
    from problems.contact.newtonian_clip import source_poses

    source_name, kwargs = BUILT[name]
    source = read_motion(Path(data) / f"{source_name}.h5")
    fitted = {} if fitted is None else fitted
    if source_name not in fitted:
        fitted[source_name] = source_poses(source)
    if source_name == "deepmimic_run":
        from problems.contact.synthetic_running import build_running

        return build_running(source, poses=fitted[source_name], **kwargs)[0]
    from problems.contact.synthetic_flight import build_flight

    return build_flight(source, poses=fitted[source_name], **kwargs)[0]


def truth_scores(result) -> dict:
    """The construction's own checks and the estimate against the truth: the mean of the
    total ground reaction along z (the truth's ``total_force_n``; the estimate's over all
    contact points), both in body weights over the output frames, and the flight fraction."""
    attrs = result.motion.reference_attrs
    weight = result.fit.body.total_mass * STANDARD_GRAVITY
    frames = result.kinematics.frames
    truth = np.asarray(attrs["total_force_n"], float)[frames]
    estimated = result.forces.contact.sum(axis=1)
    up = np.asarray(result.motion.up, float)
    return {"mean_vertical_bw": float(np.mean(truth @ up) / weight),
            "estimated_mean_vertical_bw": float(np.mean(estimated @ up) / weight),
            "total_vertical_correlation": float(np.corrcoef(estimated @ up, truth @ up)[0, 1]),
            "flight_fraction": float(attrs["flight_fraction"]), "impulse_error_ns": float(attrs["impulse_error_ns"]),
            "flight_acceleration_error_mps2": float(attrs["flight_acceleration_error_mps2"]),
            "foot_drift_m": float(attrs["foot_drift_m"]), "construction": str(attrs["construction"])}
