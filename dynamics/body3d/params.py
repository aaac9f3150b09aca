"""Body size of the 12-part body: the parameter dataclass and its derived dimensions.

:class:`BodyParams` holds what a subject is described by (height, mass, sex and, optionally,
measured lengths); :func:`dimensions` turns it into every length the skeleton needs and the
de Leva segment parameters (:func:`dynamics.anthropometry.segment_parameters`).

Keys accepted in ``BodyParams.lengths`` (metres):

* de Leva segments used by the body (Table 2.4): ``head_neck`` (vertex-cervicale),
  ``upper_trunk`` (cervicale-xiphoid), ``mid_trunk`` (xiphoid-navel), ``lower_trunk``
  (navel-hip joints), ``upper_arm``, ``forearm``, ``hand``, ``thigh``, ``shank``, ``foot``
  (heel-toe tip), and ``trunk`` (cervicale-hip joints), which rescales the three trunk
  parts proportionally (it cannot be combined with them).
* body dimensions that de Leva does not tabulate, with defaults as fractions of height
  (``GEOMETRY_DEFAULTS``): ``hip_width`` (between the hip joint centres), ``shoulder_width``
  (between the shoulder joint centres), ``shoulder_drop`` (cervicale height minus shoulder
  joint height), ``ankle_height`` (ankle joint centre above the sole), ``foot_width``.

A length changes that segment's geometry and its moments of inertia (radius of gyration x
length), never its mass (mass fraction x body mass).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping, Optional

from dynamics.anthropometry import SegmentParameters, Sex, parse_sex, segment_parameters

DE_LEVA_SEGMENTS: tuple[str, ...] = (
    "head_neck",
    "upper_trunk",
    "mid_trunk",
    "lower_trunk",
    "upper_arm",
    "forearm",
    "hand",
    "thigh",
    "shank",
    "foot",
)
"""The de Leva rows the body is built from (``head`` and ``trunk`` rows are not used:
``head_neck`` carries the head mass, the three trunk parts carry the trunk)."""

TRUNK_PARTS: tuple[str, ...] = ("upper_trunk", "mid_trunk", "lower_trunk")

GEOMETRY_DEFAULTS: Mapping[str, float] = MappingProxyType(
    {
        "hip_width": 0.10,
        "shoulder_width": 0.19,
        "shoulder_drop": 0.04,
        "ankle_height": 0.039,
        "foot_width": 0.055,
    }
)
"""Default body dimensions as fractions of body height (rough adult values: ankle height
and foot width after Drillis & Contini; hip and shoulder joint-centre distances and the
shoulder drop below the cervicale as typical adult values). Override them with measured
values through ``BodyParams.lengths``."""

LANDMARK_HEIGHTS: tuple[str, ...] = ("heel_height", "toe_height", "mtp_height")
"""Heights (m, >= 0, default 0) above the sole of the heel, toe-tip and ball (``mtp``)
landmarks. Motion data often mark these points above the sole (markers on a shoe, the
metatarsophalangeal joint centre); they move the landmarks, never the sole or the contact
points."""

LENGTH_KEYS: tuple[str, ...] = DE_LEVA_SEGMENTS + ("trunk",) + tuple(GEOMETRY_DEFAULTS) + LANDMARK_HEIGHTS
"""Every key ``BodyParams.lengths`` accepts."""


def _positive(name: str, value: object) -> float:
    is_number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not (is_number and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def _non_negative(name: str, value: object) -> float:
    is_number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not (is_number and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class BodyParams:
    """Size of one subject.

    Attributes:
        height_m: standing height (m), > 0.
        mass_kg: body mass (kg), > 0.
        sex: ``"male"`` or ``"female"`` (any case; stored lower case): selects the de Leva
            table (2.5 or 2.6) and length percentages (2.4).
        lengths: optional measured lengths (m) by the keys of ``LENGTH_KEYS`` (see the
            module docstring); anything not given comes from de Leva / the defaults.

    Raises:
        ValueError: non-positive or non-finite height, mass or length, unknown sex, an
            unknown key in ``lengths``, or ``trunk`` given together with its parts.
    """

    height_m: float
    mass_kg: float
    sex: str = "male"
    lengths: Optional[Mapping[str, float]] = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "height_m", _positive("height_m", self.height_m))
        object.__setattr__(self, "mass_kg", _positive("mass_kg", self.mass_kg))
        object.__setattr__(self, "sex", parse_sex(self.sex).value)
        if self.lengths is None:
            return
        if not isinstance(self.lengths, Mapping):
            raise ValueError(f"lengths must be a mapping of name -> metres, got {self.lengths!r}")
        unknown = sorted(set(self.lengths) - set(LENGTH_KEYS))
        if unknown:
            raise ValueError(
                f"unknown segment names in lengths: {unknown}; known: {list(LENGTH_KEYS)}"
            )
        clean = {name: _non_negative(f"lengths[{name!r}]", value) if name in LANDMARK_HEIGHTS
                 else _positive(f"lengths[{name!r}]", value) for name, value in self.lengths.items()}
        both = sorted(set(clean) & set(TRUNK_PARTS))
        if "trunk" in clean and both:
            raise ValueError(f"give either lengths['trunk'] or its parts {both}, not both")
        object.__setattr__(self, "lengths", MappingProxyType(clean))


@dataclass(frozen=True)
class Dimensions:
    """Everything the skeleton is built from: de Leva segment parameters (SI, with the
    lengths in use) and the extra body dimensions (m). Segment masses are rescaled so that
    they sum to the body mass exactly (the printed female percentages sum to 99.99 %);
    moments of inertia are scaled with them."""

    segments: Mapping[str, SegmentParameters]
    geometry: Mapping[str, float]


def dimensions(params: BodyParams) -> Dimensions:
    """Segment parameters and body dimensions of ``params`` (see :class:`Dimensions`)."""
    sex = Sex(params.sex)
    given = dict(params.lengths or {})
    de_leva = {k: v for k, v in given.items() if k in DE_LEVA_SEGMENTS}
    if "trunk" in given:
        nominal = segment_parameters(params.height_m, params.mass_kg, sex)
        scale = given["trunk"] / sum(nominal[p].length for p in TRUNK_PARTS)
        de_leva.update({p: nominal[p].length * scale for p in TRUNK_PARTS})
    table = segment_parameters(params.height_m, params.mass_kg, sex, lengths=de_leva)
    counts = {name: (2 if name in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot") else 1)
              for name in DE_LEVA_SEGMENTS}
    total = sum(counts[name] * table[name].mass for name in DE_LEVA_SEGMENTS)
    factor = params.mass_kg / total
    segments = {
        name: SegmentParameters(
            length=table[name].length,
            mass=table[name].mass * factor,
            cm_from_proximal=table[name].cm_from_proximal,
            moments=type(table[name].moments)(*(m * factor for m in table[name].moments)),
        )
        for name in DE_LEVA_SEGMENTS
    }
    geometry = {
        name: given.get(name, fraction * params.height_m) for name, fraction in GEOMETRY_DEFAULTS.items()
    }
    geometry.update({name: given.get(name, 0.0) for name in LANDMARK_HEIGHTS})
    return Dimensions(MappingProxyType(segments), MappingProxyType(geometry))
