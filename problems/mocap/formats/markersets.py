"""Marker sets: which markers make which joint centre, built in or from a TOML file.

A marker set is TOML (read with :mod:`tomllib`)::

    name = "my_lab"
    description = "free text"
    extends = "plugin_gait_lower"      # optional: start from a built-in set, override below

    [hips]                             # rule: "harrington" (default) or "davis"
    r_asis = "RASI"
    l_asis = "LASI"
    psis = ["RPSI", "LPSI"]            # or: sacrum = "SACR"
    medial_malleoli = ["RMMAL", "LMMAL"]   # davis only, when leg_length_mm is not given

    [joints]                           # FORMATS.md names; evaluated in this order
    r_knee = { rule = "midpoint", markers = ["RLFC", "RMFC"] }
    r_heel = { rule = "marker", markers = ["RCAL"] }
    l_knee = { rule = "chord", proximal = "l_hip", markers = ["LTHI", "LKNE"], width = "knee_width_mm" }

    [clusters]                         # landmarks taken from a static trial (--static)
    "R.Knee.Lat" = ["R.Thigh.Upper", "R.Thigh.Front", "R.Thigh.Rear"]

    [parameters]                       # mm, for chord rules (or --param NAME=VALUE)
    knee_width_mm = 105
    marker_diameter_mm = 14

    [segments.pelvis]                  # a rigid segment of a model: markers and joint
    markers = { RASI = [0.02, 0.04, 0.13], LASI = [0.03, 0.03, -0.13], SACR = [-0.17, 0.04, 0.0] }
    points = { r_hip = [-0.07, -0.07, 0.09], l_hip = [-0.07, -0.07, -0.09] }   # m, segment frame

Rules (:mod:`problems.mocap.formats.joint_centres`): ``marker`` (the joint is that marker;
used for landmarks that are points of the vocabulary themselves, e.g. heel, toe tip, and
for approximations stated in the set's description), ``midpoint`` (mean of the markers),
``chord`` (Plug-in Gait: ``markers`` = [wand, lateral], offset = (``width`` + marker
diameter) / 2). ``pelvis`` is the midpoint of the hips whenever both are computed. Hips:
``harrington`` (Harrington et al. 2007) or ``davis`` (Davis et al. 1991, Plug-in Gait's),
which needs the leg length: ``leg_length_mm`` (a subject measurement, as Plug-in Gait asks)
or, failing that, the median distance from each ASIS to its medial malleolus (static trial
if given, else the trial), mean of both sides; and ``marker_diameter_mm``.

``[segments]`` places joint centres as a (scaled) musculoskeletal model does: each segment
lists >= 3 of its markers and its joint centres in the segment's own frame (m, any
right-handed axes, e.g. an OpenSim ``.osim`` model's marker ``location`` and joint offsets);
in each frame the segment's pose is the least-squares rigid fit of those marker coordinates
to the trial's markers (:func:`~problems.mocap.formats.joint_centres.rigid_fit`) and its
points move with it. A joint a segment gives is not also taken from ``[hips]``/``[joints]``.

A marker a rule needs that the trial lacks is looked up in ``[clusters]``: the static
trial (``--static``) must hold it and its cluster, the trial the cluster. Anything still
missing is a :class:`MarkerSetError` naming the marker.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Mapping

import numpy as np

from problems.mocap.formats import joint_centres as jc
from problems.mocap.formats.common import FormatError, Markers
from problems.mocap.motion import JOINT_NAMES

RULES = ("marker", "midpoint", "chord")
HIP_RULES = ("harrington", "davis")

GAIT2354_LANDMARKS = '''
name = "gait2354_landmarks"
description = """OpenSim Gait2354 example markers by landmark rules: Harrington hips, epicondyle
and malleolus midpoints (R/L.Knee.Lat/Med and R/L.Ankle.Lat/Med come from the static trial,
carried by the thigh and shank clusters). Shoulders are
the acromion markers and elbows the (lateral) elbow markers, not joint centres: expect
them 3-6 cm from a glenohumeral or elbow centre. No neck (no C7 marker), no lumbar."""

[hips]
r_asis = "R.ASIS"
l_asis = "L.ASIS"
sacrum = "V.Sacral"

[joints]
r_knee = { rule = "midpoint", markers = ["R.Knee.Lat", "R.Knee.Med"] }
l_knee = { rule = "midpoint", markers = ["L.Knee.Lat", "L.Knee.Med"] }
r_ankle = { rule = "midpoint", markers = ["R.Ankle.Lat", "R.Ankle.Med"] }
l_ankle = { rule = "midpoint", markers = ["L.Ankle.Lat", "L.Ankle.Med"] }
r_heel = { rule = "marker", markers = ["R.Heel"] }
l_heel = { rule = "marker", markers = ["L.Heel"] }
r_toe = { rule = "marker", markers = ["R.Toe.Tip"] }
l_toe = { rule = "marker", markers = ["L.Toe.Tip"] }
r_mtp = { rule = "midpoint", markers = ["R.Toe.Lat", "R.Toe.Med"] }
l_mtp = { rule = "midpoint", markers = ["L.Toe.Lat", "L.Toe.Med"] }
head = { rule = "marker", markers = ["Top.Head"] }
r_shoulder = { rule = "marker", markers = ["R.Acromium"] }
l_shoulder = { rule = "marker", markers = ["L.Acromium"] }
r_elbow = { rule = "marker", markers = ["R.Elbow"] }
l_elbow = { rule = "marker", markers = ["L.Elbow"] }
r_wrist = { rule = "midpoint", markers = ["R.Wrist.Med", "R.Wrist.Lat"] }
l_wrist = { rule = "midpoint", markers = ["L.Wrist.Med", "L.Wrist.Lat"] }

[clusters]
"R.Knee.Lat" = ["R.Thigh.Upper", "R.Thigh.Front", "R.Thigh.Rear"]
"R.Knee.Med" = ["R.Thigh.Upper", "R.Thigh.Front", "R.Thigh.Rear"]
"L.Knee.Lat" = ["L.Thigh.Upper", "L.Thigh.Front", "L.Thigh.Rear"]
"L.Knee.Med" = ["L.Thigh.Upper", "L.Thigh.Front", "L.Thigh.Rear"]
"R.Ankle.Lat" = ["R.Shank.Upper", "R.Shank.Front", "R.Shank.Rear"]
"R.Ankle.Med" = ["R.Shank.Upper", "R.Shank.Front", "R.Shank.Rear"]
"L.Ankle.Lat" = ["L.Shank.Upper", "L.Shank.Front", "L.Shank.Rear"]
"L.Ankle.Med" = ["L.Shank.Upper", "L.Shank.Front", "L.Shank.Rear"]
'''

GAIT2354 = '''
name = "gait2354"
extends = "gait2354_landmarks"
description = """OpenSim Gait2354 example markers, hips, knees and ankles placed as the scaled
OpenSim model of the example places them: segment coordinates from
Pipelines/Gait2354_Simbody/OutputReference/subject01_simbody.osim (opensim-org/opensim-models,
the model the example's IK was solved with, i.e. the generic Gait2354 scaled to
subject01_static.trc by OpenSim's Scale tool, markers placed on that static trial): hips =
the pelvis's hip_r/hip_l joint offsets, knee = the tibia origin, ankle = the tibia's
ankle_r/ankle_l offset, each carried by the rigid fit of its segment's marker coordinates
(pelvis: R/L.ASIS, V.Sacral; tibia: R/L.Shank.Upper/Front/Rear). The numbers belong to
that subject: for another subject, take them from their own scaled .osim (a TOML set with
[segments]). Other joints as gait2354_landmarks; no static trial needed."""

[segments.pelvis]
markers = { "R.ASIS" = [0.0228989, 0.0358624, 0.130116], "L.ASIS" = [0.0291329, 0.0276591, -0.131894], "V.Sacral" = [-0.172091, 0.0400029, 0.00619843] }
points = { r_hip = [-0.0724376, -0.0677245, 0.0855522], l_hip = [-0.0724376, -0.0677245, -0.0855522] }

[segments.tibia_r]
markers = { "R.Shank.Upper" = [-0.0233139, -0.0603613, 0.070733], "R.Shank.Front" = [0.0516752, -0.0954298, 0.0163046], "R.Shank.Rear" = [-0.00738164, -0.145526, 0.0800029] }
points = { r_knee = [0.0, 0.0, 0.0], r_ankle = [0.0, -0.425065, 0.0] }

[segments.tibia_l]
markers = { "L.Shank.Upper" = [0.00398588, -0.071611, -0.0777086], "L.Shank.Front" = [0.0481427, -0.121536, -0.0223037], "L.Shank.Rear" = [-0.0132436, -0.114739, -0.0885072] }
points = { l_knee = [0.0, 0.0, 0.0], l_ankle = [0.0, -0.425065, 0.0] }
'''

PLUGIN_GAIT_LOWER = '''
name = "plugin_gait_lower"
description = """Vicon Plug-in Gait lower body (LASI RASI LPSI RPSI, LTHI LKNE LTIB LANK
LHEE LTOE and the right side). Knee and ankle by Plug-in Gait's chord function with the
subject's knee and ankle widths and the hips by Plug-in Gait's Davis et al. (1991)
regression with the leg length (--param knee_width_mm=... ankle_width_mm=...
leg_length_mm=...). PiG's TOE marker sits on the second metatarsal head, so it gives mtp,
not toe."""

[hips]
rule = "davis"
r_asis = "RASI"
l_asis = "LASI"
psis = ["RPSI", "LPSI"]

[joints]
r_knee = { rule = "chord", proximal = "r_hip", markers = ["RTHI", "RKNE"], width = "knee_width_mm" }
l_knee = { rule = "chord", proximal = "l_hip", markers = ["LTHI", "LKNE"], width = "knee_width_mm" }
r_ankle = { rule = "chord", proximal = "r_knee", markers = ["RTIB", "RANK"], width = "ankle_width_mm" }
l_ankle = { rule = "chord", proximal = "l_knee", markers = ["LTIB", "LANK"], width = "ankle_width_mm" }
r_heel = { rule = "marker", markers = ["RHEE"] }
l_heel = { rule = "marker", markers = ["LHEE"] }
r_mtp = { rule = "marker", markers = ["RTOE"] }
l_mtp = { rule = "marker", markers = ["LTOE"] }

[parameters]
marker_diameter_mm = 14.0
'''

BUILTIN = MappingProxyType({"gait2354": GAIT2354, "gait2354_landmarks": GAIT2354_LANDMARKS,
                            "plugin_gait_lower": PLUGIN_GAIT_LOWER})


class MarkerSetError(ValueError):
    """A marker set that is malformed or does not fit the trial (one line)."""


@dataclass(frozen=True)
class JointRule:
    joint: str
    rule: str
    markers: tuple[str, ...]
    proximal: str | None = None
    width: str | None = None


@dataclass(frozen=True)
class Segment:
    """A rigid model segment: its markers' and joint centres' coordinates (m) in its frame."""

    name: str
    markers: tuple[str, ...]
    marker_coordinates: tuple[tuple[float, float, float], ...]
    points: Mapping[str, tuple[float, float, float]]


@dataclass(frozen=True)
class MarkerSet:
    """A parsed marker set (see the module docstring)."""

    name: str
    description: str
    hips: Mapping[str, Any] | None
    joints: tuple[JointRule, ...]
    clusters: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    parameters: Mapping[str, float] = field(default_factory=dict)
    segments: tuple[Segment, ...] = ()

    def with_parameters(self, values: Mapping[str, float]) -> "MarkerSet":
        return MarkerSet(self.name, self.description, self.hips, self.joints, self.clusters,
                         {**self.parameters, **values}, self.segments)

    def segment_joints(self) -> frozenset[str]:
        """The joints the ``[segments]`` place."""
        return frozenset(j for seg in self.segments for j in seg.points)


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def _parse(data: dict, where: str) -> MarkerSet:
    if "extends" in data:
        parent = data.pop("extends")
        if parent not in BUILTIN:
            raise MarkerSetError(f"{where}: extends unknown built-in set {parent!r} (built in: {', '.join(BUILTIN)})")
        data = _merge(tomllib.loads(BUILTIN[parent]), data)
    unknown = set(data) - {"name", "description", "hips", "joints", "clusters", "parameters", "segments"}
    if unknown:
        raise MarkerSetError(f"{where}: unknown keys {sorted(unknown)}")
    hips = data.get("hips")
    if hips is not None:
        if not {"r_asis", "l_asis"} <= set(hips) or ("psis" in hips) == ("sacrum" in hips):
            raise MarkerSetError(f"{where}: [hips] needs r_asis, l_asis and one of psis = [R, L] or sacrum")
        if hips.get("rule", "harrington") not in HIP_RULES:
            raise MarkerSetError(f"{where}: [hips] rule must be one of {', '.join(HIP_RULES)}")
    joints = []
    for joint, spec in data.get("joints", {}).items():
        if joint not in JOINT_NAMES or joint == "pelvis":
            raise MarkerSetError(f"{where}: [joints] {joint!r} is not a FORMATS.md joint name other than pelvis")
        if not isinstance(spec, dict) or spec.get("rule") not in RULES:
            raise MarkerSetError(f"{where}: joint {joint}: rule must be one of {', '.join(RULES)}")
        markers = tuple(spec.get("markers", ()))
        need = {"marker": 1, "chord": 2}.get(spec["rule"])
        if not markers or not all(isinstance(m, str) for m in markers) or (need and len(markers) != need):
            raise MarkerSetError(f"{where}: joint {joint}: rule {spec['rule']} needs "
                                 f"{need or 'one or more'} marker name(s) in 'markers'")
        if spec["rule"] == "chord" and not (spec.get("proximal") and spec.get("width")):
            raise MarkerSetError(f"{where}: joint {joint}: a chord rule needs 'proximal' and 'width'")
        joints.append(JointRule(joint, spec["rule"], markers, spec.get("proximal"), spec.get("width")))
    clusters = {k: tuple(v) for k, v in data.get("clusters", {}).items()}
    for landmark, cluster in clusters.items():
        if len(cluster) < 3:
            raise MarkerSetError(f"{where}: cluster of {landmark!r} needs at least 3 markers")
    try:
        parameters = {k: float(v) for k, v in data.get("parameters", {}).items()}
    except (TypeError, ValueError):
        raise MarkerSetError(f"{where}: [parameters] must be numbers") from None
    return MarkerSet(str(data.get("name", where)), str(data.get("description", "")), hips, tuple(joints),
                     clusters, parameters, _segments(data.get("segments", {}), where))


def _triple(value: Any) -> tuple[float, float, float] | None:
    """Three finite numbers as floats, else None."""
    if not isinstance(value, list) or len(value) != 3 or \
            not all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value):
        return None
    return (float(value[0]), float(value[1]), float(value[2]))


def _segments(table: Any, where: str) -> tuple[Segment, ...]:
    """Parse ``[segments]`` (see the module docstring)."""
    if not isinstance(table, dict):
        raise MarkerSetError(f"{where}: [segments] must be a table of segments")
    out, seen = [], set()
    for name, spec in table.items():
        if not isinstance(spec, dict) or set(spec) != {"markers", "points"} or \
                not isinstance(spec["markers"], dict) or not isinstance(spec["points"], dict):
            raise MarkerSetError(f"{where}: segment {name}: needs exactly 'markers' and 'points' tables")
        coordinates = {m: _triple(v) for m, v in spec["markers"].items()}
        points = {j: _triple(v) for j, v in spec["points"].items()}
        bad = [k for k, v in {**coordinates, **points}.items() if v is None]
        if bad:
            raise MarkerSetError(f"{where}: segment {name}: {bad[0]!r} must be [x, y, z] in metres")
        if len(coordinates) < 3:
            raise MarkerSetError(f"{where}: segment {name} needs at least 3 markers")
        for joint in points:
            if joint not in JOINT_NAMES or joint == "pelvis":
                raise MarkerSetError(f"{where}: segment {name}: {joint!r} is not a FORMATS.md joint name other than pelvis")
            if joint in seen:
                raise MarkerSetError(f"{where}: joint {joint} is placed by two segments")
            seen.add(joint)
        out.append(Segment(str(name), tuple(coordinates), tuple(coordinates.values()), MappingProxyType(points)))
    return tuple(out)


def load_markerset(name_or_path: str | os.PathLike[str]) -> MarkerSet:
    """A built-in set by name (:data:`BUILTIN`) or a TOML file (``.toml``)."""
    key = os.fspath(name_or_path)
    if key in BUILTIN:
        return _parse(tomllib.loads(BUILTIN[key]), key)
    path = Path(key)
    if path.suffix.lower() != ".toml":
        raise MarkerSetError(f"unknown marker set {key!r} (built in: {', '.join(BUILTIN)}; or a .toml file)")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise MarkerSetError(f"{key}: cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise MarkerSetError(f"{key}: not valid TOML: {str(exc).splitlines()[0]}") from None
    return _parse(data, key)


def markers_needed(markerset: MarkerSet) -> frozenset[str]:
    """Every marker label the set's rules read (segments, the hips unless segments place
    both, joint rules whose joint no segment places)."""
    placed = markerset.segment_joints()
    need = {m for seg in markerset.segments for m in seg.markers}
    h = markerset.hips
    if h is not None and not {"r_hip", "l_hip"} <= placed:
        need |= {h["r_asis"], h["l_asis"], *(h["psis"] if "psis" in h else [h["sacrum"]])}
    need |= {m for rule in markerset.joints if rule.joint not in placed for m in rule.markers}
    return frozenset(need)


def _still_median(static: Markers, labels: tuple[str, ...]) -> np.ndarray:
    """(len(labels), 3) median positions over the static frames where all are seen."""
    P = np.stack([static.marker(n) for n in labels], axis=1)
    ok = np.all(np.isfinite(P), axis=(1, 2))
    if not ok.any():
        raise MarkerSetError(f"the static trial never sees all of {', '.join(labels)} at once")
    return np.median(P[ok], axis=0)


class _Resolver:
    """Marker trajectories of the trial, landmarks from the static trial where needed."""

    def __init__(self, markerset: MarkerSet, trial: Markers, static: Markers | None, source: str):
        self.set, self.trial, self.static, self.source = markerset, trial, static, source

    def __call__(self, label: str) -> np.ndarray:
        if label in self.trial.labels:
            return self.trial.marker(label)
        cluster = self.set.clusters.get(label)
        if cluster is None:
            raise MarkerSetError(f"marker set {self.set.name} needs marker {label!r}, which {self.source} lacks")
        if self.static is None:
            raise MarkerSetError(f"marker set {self.set.name} needs marker {label!r}, which {self.source} lacks: "
                                 f"give a static trial with it (--static)")
        for name in (label, *cluster):
            if name not in self.static.labels:
                raise MarkerSetError(f"marker set {self.set.name} needs {name!r} in the static trial, which lacks it")
        missing = [n for n in cluster if n not in self.trial.labels]
        if missing:
            raise MarkerSetError(f"marker set {self.set.name}: cluster marker {missing[0]!r} of {label!r} "
                                 f"is not in {self.source}")
        still = _still_median(self.static, (label, *cluster))
        moving = np.stack([self.trial.marker(n) for n in cluster], axis=1)
        return jc.rigid_transfer(still[0], still[1:], moving)


def _parameter(markerset: MarkerSet, name: str) -> float:
    if name not in markerset.parameters:
        raise MarkerSetError(f"marker set {markerset.name} needs parameter {name} (--param {name}=VALUE, mm)")
    return markerset.parameters[name]


def _leg_length(markerset: MarkerSet, trial: Markers, static: Markers | None, source: str) -> float:
    """Leg length (m) for the Davis hips: the ``leg_length_mm`` parameter, else the median
    ASIS-to-medial-malleolus distance (static trial if it has the markers), mean of both sides."""
    if "leg_length_mm" in markerset.parameters:
        return 1e-3 * markerset.parameters["leg_length_mm"]
    h = markerset.hips
    if "medial_malleoli" not in h:
        raise MarkerSetError(f"marker set {markerset.name} needs parameter leg_length_mm (--param leg_length_mm=VALUE, "
                             "mm) or [hips] medial_malleoli")
    pairs = ((h["r_asis"], h["medial_malleoli"][0]), (h["l_asis"], h["medial_malleoli"][1]))
    use = static if static is not None and all(n in static.labels for pair in pairs for n in pair) else trial
    lengths = []
    for asis, malleolus in pairs:
        if asis not in use.labels or malleolus not in use.labels:
            raise MarkerSetError(f"marker set {markerset.name} needs marker {malleolus!r} for the leg length, "
                                 f"which {source} lacks (or give --param leg_length_mm=VALUE)")
        d = np.linalg.norm(use.marker(asis) - use.marker(malleolus), axis=1)
        if not np.isfinite(d).any():
            raise MarkerSetError(f"marker set {markerset.name}: {asis} and {malleolus} are never seen together")
        lengths.append(float(np.nanmedian(d)))
    return float(np.mean(lengths))


def joint_centres(trial: Markers, markerset: MarkerSet, static: Markers | None = None,
                  source: str = "the trial") -> tuple[tuple[str, ...], np.ndarray]:
    """Joint names and positions (T, J, 3) m, in the trial's axes, by the set's rules.
    Raises :class:`MarkerSetError` for a marker or parameter the set needs and lacks."""
    get = _Resolver(markerset, trial, static, source)
    out: dict[str, np.ndarray] = {}
    for seg in markerset.segments:
        moving = np.stack([get(m) for m in seg.markers], axis=1)
        local = np.array(seg.marker_coordinates)
        for joint, point in seg.points.items():
            out[joint] = jc.rigid_transfer(np.array(point), local, moving)
    if markerset.hips is not None and not {"r_hip", "l_hip"} <= out.keys():
        h = markerset.hips
        mid = (jc.midpoint(get(h["psis"][0]), get(h["psis"][1])) if "psis" in h else get(h["sacrum"]))
        if h.get("rule", "harrington") == "davis":
            out["r_hip"], out["l_hip"] = jc.davis_hips(get(h["r_asis"]), get(h["l_asis"]), mid,
                                                       _leg_length(markerset, trial, static, source),
                                                       0.5e-3 * _parameter(markerset, "marker_diameter_mm"))
        else:
            out["r_hip"], out["l_hip"] = jc.harrington_hips(get(h["r_asis"]), get(h["l_asis"]), mid)
    if {"r_hip", "l_hip"} <= out.keys():
        out["pelvis"] = jc.midpoint(out["r_hip"], out["l_hip"])
    for rule in markerset.joints:
        if rule.joint in out:
            continue
        points = [get(m) for m in rule.markers]
        if rule.rule == "marker":
            out[rule.joint] = points[0].copy()
        elif rule.rule == "midpoint":
            out[rule.joint] = jc.midpoint(*points)
        else:
            if rule.proximal not in out:
                raise MarkerSetError(f"marker set {markerset.name}: joint {rule.joint} needs {rule.proximal!r} "
                                     "computed before it")
            offset = 0.5e-3 * (_parameter(markerset, rule.width) + _parameter(markerset, "marker_diameter_mm"))
            out[rule.joint] = jc.chord(out[rule.proximal], points[0], points[1], offset)
    names = tuple(n for n in JOINT_NAMES if n in out)
    if not names:
        raise FormatError(None, f"marker set {markerset.name} defines no joint")
    return names, np.stack([out[n] for n in names], axis=1)
