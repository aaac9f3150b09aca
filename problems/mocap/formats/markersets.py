"""Marker sets: which markers make which joint centre, built in or from a TOML file.

A marker set is TOML (read with :mod:`tomllib`)::

    name = "my_lab"
    description = "free text"
    extends = "plugin_gait_lower"      # optional: start from a built-in set, override below

    [hips]                             # rule: "harrington" (default), "harrington_ll", "davis", "bell", "hara"
    r_asis = "RASI"
    l_asis = "LASI"
    psis = ["RPSI", "LPSI"]            # or: sacrum = "SACR"
    medial_malleoli = ["RMMAL", "LMMAL"]   # rules with a leg length, when leg_length_mm is not given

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
``harrington`` (Harrington et al. 2007, pelvic width and depth), ``bell`` (Bell et al. 1990,
pelvic width), and three that need the leg length: ``harrington_ll`` (Harrington's equations
with it), ``hara`` (Hara et al. 2016, leg length alone) and ``davis`` (Davis et al. 1991,
Plug-in Gait's, also ``marker_diameter_mm``). The leg length is ``leg_length_mm`` (a subject
measurement, as Plug-in Gait asks) or, failing that, the median distance from each ASIS to
its medial malleolus (static trial if given, else the trial), mean of both sides.

``[segments]`` places joint centres as a (scaled) musculoskeletal model does: each segment
lists >= 3 of its markers and its joint centres in the segment's own frame (m, any
right-handed axes, e.g. an OpenSim ``.osim`` model's marker ``location`` and joint offsets);
in each frame the segment's pose is the least-squares rigid fit of those marker coordinates
to the trial's markers (:func:`~problems.mocap.formats.joint_centres.rigid_fit`) and its
points move with it. A joint a segment gives is not also taken from ``[hips]``/``[joints]``.

``model = "gait2354_legs"`` places hips, knees, ankles and mtp by inverse kinematics of the
scaled OpenSim Gait2354 model's legs (:mod:`~problems.mocap.formats.leg_ik`, which lists
the markers it needs); ``model = "gait2354_generic"`` does the same with the generic model
scaled to the static trial (``--static``) as OpenSim's Scale tool does
(:mod:`~problems.mocap.formats.scaling`); the set's other rules give the rest.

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
from problems.mocap.formats import leg_ik, scaling
from problems.mocap.formats.builtin_sets import BUILTIN
from problems.mocap.formats.common import FormatError, Markers
from problems.mocap.motion import JOINT_NAMES

RULES = ("marker", "midpoint", "chord")
MODELS = MappingProxyType({"gait2354_legs": leg_ik, "gait2354_generic": scaling})
"""``model = NAME``: joint centres by IK of a built-in model (module: its MARKERS, JOINTS,
joint_centres; NEEDS_STATIC: the model is scaled to the static trial first)."""
HIP_RULES = ("harrington", "harrington_ll", "davis", "bell", "hara")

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
    model: str | None = None

    def with_parameters(self, values: Mapping[str, float]) -> "MarkerSet":
        return MarkerSet(self.name, self.description, self.hips, self.joints, self.clusters,
                         {**self.parameters, **values}, self.segments, self.model)

    def segment_joints(self) -> frozenset[str]:
        """The joints the ``model`` and the ``[segments]`` place."""
        placed = set(MODELS[self.model].JOINTS) if self.model else set()
        return frozenset(placed | {j for seg in self.segments for j in seg.points})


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
    unknown = set(data) - {"name", "description", "hips", "joints", "clusters", "parameters", "segments", "model"}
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
    model = data.get("model")
    if model is not None and model not in MODELS:
        raise MarkerSetError(f"{where}: model must be one of {', '.join(MODELS)}")
    segments = _segments(data.get("segments", {}), where)
    if model and {j for seg in segments for j in seg.points} & set(MODELS[model].JOINTS):
        raise MarkerSetError(f"{where}: a segment places a joint the model {model} places")
    return MarkerSet(str(data.get("name", where)), str(data.get("description", "")), hips, tuple(joints),
                     clusters, parameters, segments, model)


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
    if markerset.model:
        need |= {m for body in MODELS[markerset.model].MARKERS.values() for m in body}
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
    """Leg length (m) for the hip rules that use it: the ``leg_length_mm`` parameter, else the median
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
    if markerset.model:
        model = MODELS[markerset.model]
        if not getattr(model, "NEEDS_STATIC", False):
            out.update(model.joint_centres(get)[0])
        elif static is None:
            raise MarkerSetError(f"marker set {markerset.name} scales its model to a static trial: give --static FILE")
        else:
            try:
                out.update(model.joint_centres(get, static)[0])
            except ValueError as e:
                raise MarkerSetError(f"marker set {markerset.name}: {e}") from None
    for seg in markerset.segments:
        moving = np.stack([get(m) for m in seg.markers], axis=1)
        local = np.array(seg.marker_coordinates)
        for joint, point in seg.points.items():
            out[joint] = jc.rigid_transfer(np.array(point), local, moving)
    if markerset.hips is not None and not {"r_hip", "l_hip"} <= out.keys():
        h = markerset.hips
        mid = (jc.midpoint(get(h["psis"][0]), get(h["psis"][1])) if "psis" in h else get(h["sacrum"]))
        asis, rule = (get(h["r_asis"]), get(h["l_asis"]), mid), h.get("rule", "harrington")
        if rule == "davis":
            out["r_hip"], out["l_hip"] = jc.davis_hips(*asis, _leg_length(markerset, trial, static, source),
                                                       0.5e-3 * _parameter(markerset, "marker_diameter_mm"))
        elif rule in ("harrington_ll", "hara"):
            rule_hips = jc.hara_hips if rule == "hara" else jc.harrington_hips
            out["r_hip"], out["l_hip"] = rule_hips(*asis, _leg_length(markerset, trial, static, source))
        else:
            out["r_hip"], out["l_hip"] = (jc.bell_hips if rule == "bell" else jc.harrington_hips)(*asis)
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
