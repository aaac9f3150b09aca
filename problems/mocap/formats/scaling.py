"""The generic OpenSim Gait2354 legs scaled to a subject's static trial, as OpenSim's Scale tool does.

A user with their own subject has no scaled model: this module makes one from the generic
model and a static trial, then :mod:`~problems.mocap.formats.leg_ik` poses it in the
moving trial (``model = "gait2354_generic"`` in a marker set, ``--static`` required).

1. **Scale** (OpenSim's ModelScaler, "measurements"): each measurement's factor is the mean
   over its marker pairs of (distance in the static trial, averaged over
   :data:`TIME_RANGE`) / (distance between the generic model's markers in its default pose,
   every coordinate 0), applied uniformly (x, y, z) to its bodies (:data:`MEASUREMENTS`).
   A body's marker coordinates and the offsets of the joints it is the parent of scale by
   its factor; the knee's coupled translation by the femur's.
2. **Place markers** (OpenSim's MarkerPlacer): one IK frame of the scaled model on the
   static markers averaged over :data:`TIME_RANGE`, with the example's weights
   (:data:`STATIC_WEIGHTS`: 1000 for the bony landmarks, 1 for cluster markers, and the
   subtalar angles held to 0 with weight 1000), then every marker (none is fixed) is moved
   to its measured position, expressed in its body's frame at that pose.

Numbers: the generic model's markers are ``gait2354_Scale_MarkerSet.xml`` and its joint
offsets those of ``gait2354_simbody.osim`` (opensim-org/opensim-core,
``Applications/Scale/test``; the model: Delp et al. 1990, Anderson and Pandy 1999; the
example's files are in opensim-models, CC BY 3.0); the measurements, time range and
weights are the example's ``subject01_Setup_Scale.xml``. That setup also overrides the
femur and tibia factors by hand (``manualScale`` 1.14724 and 0.988523, its
:data:`EXAMPLE_MANUAL`), which OpenSim's documentation of that ScaleSet (OpenSim 2.4,
"Manual Scaling File") says came from a utility computing segment lengths from functional
joint centres that OpenSim does not ship; no marker pair of the static trial gives them
(tests/mocap/test_formats_scaling.py). The generic route here uses the measurements only,
as a user without such numbers would (``manual`` takes them). Coordinates are OpenSim's (x anterior,
y up, z right); everything works in any right-handed world axes.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np

from problems.mocap.formats import leg_ik
from problems.mocap.formats.common import Markers

_R = {  # right-side generic markers, m, in their body frames (gait2354_Scale_MarkerSet.xml)
    "femur": {"Thigh.Upper": (0.018, -0.2, 0.064), "Thigh.Front": (0.08, -0.25, 0.0047), "Thigh.Rear": (0.01, -0.3, 0.06),
              "Knee.Lat": (0.0, -0.404, 0.05), "Knee.Med": (0.0, -0.404, -0.05)},
    "tibia": {"Shank.Upper": (0.005, -0.065, 0.05), "Shank.Front": (0.05, -0.08, 0.0), "Shank.Rear": (0.02, -0.13, 0.05),
              "Ankle.Lat": (-0.005, -0.41, 0.053), "Ankle.Med": (0.006, -0.3888, -0.038)},
    "calcn": {"Heel": (-0.02, 0.02, 0.0), "Midfoot.Sup": (0.13, 0.03, -0.03), "Midfoot.Lat": (0.1, 0.02, 0.04),
              "Toe.Lat": (0.19, 0.0, 0.065), "Toe.Med": (0.19, 0.005, -0.04), "Toe.Tip": (0.26, 0.005, 0.0)},
}


def _side(s: str) -> dict[str, Mapping[str, tuple[float, float, float]]]:
    """One side's generic markers: the left mirrors z, except L.Shank.Rear, which the marker
    set puts at x = -0.02 (the right's is +0.02)."""
    out = {}
    for body, markers in _R.items():
        out[f"{body}_{s}"] = {f"{s.upper()}.{n}": (x, y, z if s == "r" else -z) for n, (x, y, z) in markers.items()}
    if s == "l":
        out["tibia_l"]["L.Shank.Rear"] = (-0.02, -0.13, -0.05)
    return {body: MappingProxyType(markers) for body, markers in out.items()}


GENERIC = leg_ik.LegModel(
    markers=MappingProxyType({"pelvis": MappingProxyType({"R.ASIS": (0.02, 0.03, 0.128), "L.ASIS": (0.02, 0.03, -0.128),
                                                          "V.Sacral": (-0.16, 0.04, 0.0)}),
                              **_side("r"), **_side("l")}),
    hip=MappingProxyType({"r": (-0.0707, -0.0661, 0.0835), "l": (-0.0707, -0.0661, -0.0835)}),
    femur_scale=1.0,
    ankle=(0.0, -0.43, 0.0),
    subtalar=MappingProxyType({"r": (-0.04877, -0.04195, 0.00792), "l": (-0.04877, -0.04195, -0.00792)}),
    mtp=MappingProxyType({"r": (0.1788, -0.002, 0.00108), "l": (0.1788, -0.002, -0.00108)}),
)
"""The unscaled Gait2354 legs with the scale marker set's markers (walk and static landmarks)."""

MEASUREMENTS: Mapping[str, tuple[tuple[tuple[str, str], ...], tuple[str, ...]]] = MappingProxyType({
    "pelvis": ((("R.ASIS", "L.ASIS"),), ("pelvis",)),
    "thigh": ((("R.ASIS", "R.Knee.Lat"), ("L.ASIS", "L.Knee.Lat")), ("femur_r", "femur_l")),
    "shank": ((("R.Knee.Lat", "R.Ankle.Lat"), ("L.Knee.Lat", "L.Ankle.Lat")), ("tibia_r", "tibia_l", "talus_r", "talus_l")),
    "foot": ((("R.Heel", "R.Toe.Tip"), ("L.Heel", "L.Toe.Tip")), ("calcn_r", "calcn_l")),
})
"""Measurement: (marker pairs, bodies it scales), subject01_Setup_Scale.xml (legs)."""
TIME_RANGE = (1.0, 2.0)
"""Static-trial time range (s) the distances and positions are averaged over."""
LANDMARKS = frozenset({"R.ASIS", "L.ASIS", "V.Sacral", "R.Knee.Lat", "R.Knee.Med", "L.Knee.Lat", "L.Knee.Med",
                       "R.Ankle.Lat", "R.Ankle.Med", "L.Ankle.Lat", "L.Ankle.Med", "R.Heel", "L.Heel", "R.Toe.Tip",
                       "L.Toe.Tip"})
STATIC_WEIGHTS = (1000.0, 1.0, 1000.0)
"""Marker-placement IK weights: the landmarks (:data:`LANDMARKS`), the other markers, the
subtalar angles' coordinate tasks (held to 0)."""
EXAMPLE_MANUAL = MappingProxyType({"femur_r": 1.14724, "femur_l": 1.14724, "tibia_r": 0.988523, "tibia_l": 0.988523})
"""The example setup's hand-set factors, which override its femur and tibia measurements."""

MARKERS = leg_ik.MARKERS
"""The moving trial's markers the fit needs (the same as the subject model's)."""
JOINTS = leg_ik.JOINTS
NEEDS_STATIC = True


def _still(static: Markers, labels) -> np.ndarray:
    """(n, 3) static positions averaged over :data:`TIME_RANGE` (frames where all are seen)."""
    missing = [n for n in labels if n not in static.labels]
    if missing:
        raise ValueError(f"the static trial lacks {', '.join(missing)}")
    t = static.t0 + np.arange(static.n_frames) / static.rate
    P = np.stack([static.marker(n) for n in labels], axis=1)[(t >= TIME_RANGE[0] - 1e-9) & (t <= TIME_RANGE[1] + 1e-9)]
    P = P[np.all(np.isfinite(P), axis=(1, 2))]
    if not len(P):
        raise ValueError(f"the static trial never sees all of its scale markers between {TIME_RANGE[0]} and {TIME_RANGE[1]} s")
    return P


def scale_factors(static: Markers) -> dict[str, float]:
    """Every scaled body's factor {body: s} by :data:`MEASUREMENTS` (see the module docstring)."""
    markers, _ = leg_ik.pose(np.zeros((1, leg_ik.N_Q)), GENERIC)
    where = {n: markers[b][0, i] for b, m in GENERIC.markers.items() for i, n in enumerate(m)}
    out = {}
    for pairs, bodies in MEASUREMENTS.values():
        ratios = []
        for a, b in pairs:
            P = _still(static, (a, b))
            ratios.append(np.mean(np.linalg.norm(P[:, 0] - P[:, 1], axis=1)) / np.linalg.norm(where[a] - where[b]))
        out.update({body: float(np.mean(ratios)) for body in bodies})
    return out


def scaled(factors: Mapping[str, float]) -> leg_ik.LegModel:
    """The generic legs with the body factors applied (see the module docstring)."""
    g = GENERIC
    mul = lambda v, s: tuple(s * np.asarray(v))
    return leg_ik.LegModel(
        markers={b: {n: mul(p, factors[b]) for n, p in m.items()} for b, m in g.markers.items()},
        hip={s: mul(g.hip[s], factors["pelvis"]) for s in "rl"},
        femur_scale=float(np.mean([factors["femur_r"], factors["femur_l"]])),
        ankle=mul(g.ankle, np.mean([factors["tibia_r"], factors["tibia_l"]])),
        subtalar={s: mul(g.subtalar[s], factors[f"talus_{s}"]) for s in "rl"},
        mtp={s: mul(g.mtp[s], factors[f"calcn_{s}"]) for s in "rl"},
    )


def placed(model: leg_ik.LegModel, static: Markers) -> tuple[leg_ik.LegModel, float]:
    """The model with its markers moved onto the static trial (see the module docstring),
    keeping only the moving trial's markers (:data:`MARKERS`), and the placement IK's
    landmark RMS (m) before the move."""
    still = {b: _still(static, tuple(m)).mean(axis=0)[None] for b, m in model.markers.items()}
    landmark, other, coordinate = STATIC_WEIGHTS
    weights = {b: np.array([landmark if n in LANDMARKS else other for n in m]) for b, m in model.markers.items()}
    q, _ = leg_ik.fit(still, model, weights, coordinate)
    frames = leg_ik.segment_frames(q, model)
    markers, _ = leg_ik.pose(q, model)
    miss = [np.linalg.norm(markers[b][0, i] - still[b][0, i]) for b, m in model.markers.items()
            for i, n in enumerate(m) if n in LANDMARKS]
    moved = {}
    for body, labels in MARKERS.items():
        R, origin = frames[body]
        index = [list(model.markers[body]).index(n) for n in labels]
        moved[body] = {n: tuple(R[0].T @ (still[body][0, i] - origin[0])) for n, i in zip(labels, index)}
    new = leg_ik.LegModel(moved, model.hip, model.femur_scale, model.ankle, model.subtalar, model.mtp)
    return new, float(np.sqrt(np.mean(np.square(miss))))


def subject_model(static: Markers, manual: Mapping[str, float] | None = None) -> leg_ik.LegModel:
    """Scale (measurements, then ``manual`` factors {body: s} over them) and place markers."""
    factors = {**scale_factors(static), **(manual or {})}
    return placed(scaled(factors), static)[0]


def joint_centres(marker: Callable[[str], np.ndarray], static: Markers) -> tuple[dict[str, np.ndarray], float]:
    """Joint centres {joint: (T, 3)} and the marker RMS (m) of the moving trial
    (``marker(label)`` (T, 3), m) by IK of the generic model scaled to ``static``."""
    return leg_ik.joint_centres(marker, subject_model(static))
