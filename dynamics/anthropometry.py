"""Anthropometric tables of the thesis (Tables 2.3-2.6, after de Leva 1996 / Zatsiorsky)
and body segment parameters for a subject of given height, mass and sex.

Units: the tables are in percent as printed (lengths % of body height, masses % of body
mass, CM positions and radii of gyration % of the segment length); the relative principal
moments are in units of ``RELATIVE_MOMENT_UNIT`` (1e-4) times ``m h^2`` (body mass times
body height squared). :func:`segment_parameters` returns SI values (m, kg, kg m^2).

Axes of the principal moments (section 2.4.2): longitudinal = proximal-to-distal line of
the segment; sagittal = orthogonal to it and parallel to the sagittal plane (arms at the
sides, palms facing in); transverse = orthogonal to both. The CM lies on the
proximal-distal line.

Notes on the printed data (checked in tests/test_anthropometry.py):

* The relative-moment columns are headed "(%)", but their numbers are
  ``1e4 * mass_frac * (rg_frac * length_frac)^2``, i.e. units of 1e-4 m h^2, not 1e-2;
  "multiply the entries by m h^2" (section 2.4.2) must include that factor 1e-4.
* All 72 printed relative moments reproduce from the mass, length and radius-of-gyration
  columns to within half a unit of the last printed digit: no misprinted entry was found.
* "Head" (vertex-gonion) and "Head + Neck" (vertex-cervicale) are one mass with two
  reference lengths: their CM and radii of gyration agree after rescaling by the lengths.
* Male trunk: the three trunk sub-segments (same masses, lengths summing to the trunk
  length) put the combined CM at 51.89 % of the trunk length from the cervicale, not the
  printed 51.38 % (about 3 mm at 1.76 m); the female sub-segments reproduce the trunk CM
  (49.63 % vs 49.64 %). The values are de Leva's as published, so they are kept as printed.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from enum import Enum
from types import MappingProxyType
from typing import Mapping, NamedTuple, Optional

RELATIVE_MOMENT_UNIT = 1e-4
"""Unit of the printed relative principal moments, in multiples of m h^2."""

class Sex(str, Enum):
    FEMALE = "female"
    MALE = "male"


class Axes(NamedTuple):
    """A quantity per principal axis of a segment: sagittal, transverse, longitudinal."""

    sagittal: float
    transverse: float
    longitudinal: float


@dataclass(frozen=True)
class BodySize:
    """Table 2.3: total body mass (kg) and height (m) at the 5th, 50th, 95th percentile."""

    mass_kg: tuple[float, float, float]
    height_m: tuple[float, float, float]


@dataclass(frozen=True)
class SegmentLength:
    """Table 2.4 row: landmarks and segment length in % of body height."""

    proximal: str
    distal: str
    female: float
    male: float

    def percent(self, sex: Sex) -> float:
        return self.female if sex is Sex.FEMALE else self.male


@dataclass(frozen=True)
class MassDistribution:
    """Tables 2.5 / 2.6 row: mass (% of body mass), CM position (% of segment length from
    the proximal end), radii of gyration (% of segment length) and the printed relative
    principal moments (units of ``RELATIVE_MOMENT_UNIT`` m h^2)."""

    mass: float
    cm: float
    radii_of_gyration: Axes
    relative_moments: Axes


@dataclass(frozen=True)
class SegmentParameters:
    """One segment of a subject: length (m), mass (kg), CM distance from the proximal end
    along the segment (m), principal moments of inertia about the CM (kg m^2)."""

    length: float
    mass: float
    cm_from_proximal: float
    moments: Axes


BODY_SIZE: Mapping[Sex, BodySize] = MappingProxyType(
    {
        Sex.FEMALE: BodySize(mass_kg=(49.44, 59.85, 72.43), height_m=(1.52, 1.62, 1.72)),
        Sex.MALE: BodySize(mass_kg=(66.22, 80.42, 96.41), height_m=(1.65, 1.76, 1.90)),
    }
)
"""Table 2.3."""

SEGMENT_LENGTHS: Mapping[str, SegmentLength] = MappingProxyType(
    {
        "head_neck": SegmentLength("Vertex", "Cervicale", 14.05, 13.95),
        "head": SegmentLength("Vertex", "Gonion", 11.54, 11.68),
        "trunk": SegmentLength("Cervicale", "Hip joint", 35.44, 34.65),
        "upper_trunk": SegmentLength("Cervicale", "Xiphoid process", 13.14, 13.91),
        "mid_trunk": SegmentLength("Xiphoid process", "Navel", 11.83, 12.38),
        "lower_trunk": SegmentLength("Navel", "Hip joint", 10.46, 8.37),
        "upper_arm": SegmentLength("Shoulder joint", "Elbow joint", 15.86, 16.18),
        "forearm": SegmentLength("Elbow joint", "Wrist joint", 15.23, 15.45),
        "hand": SegmentLength("Wrist joint", "3rd Metacarpale", 4.50, 4.95),
        "thigh": SegmentLength("Hip joint", "Knee joint", 21.24, 24.25),
        "shank": SegmentLength("Knee joint", "Lateral malleolus", 24.92, 24.93),
        "foot": SegmentLength("Heel", "Toe tip", 13.16, 14.82),
    }
)
"""Table 2.4, keyed by segment name (the rows in printed order)."""

SEGMENTS: tuple[str, ...] = tuple(SEGMENT_LENGTHS)
"""Segment names, in the order of Tables 2.4-2.6."""


def _rows(table: str) -> Mapping[str, MassDistribution]:
    rows = {}
    for name, line in zip(SEGMENTS, table.strip().splitlines()):
        v = [float(s) for s in line.split()]
        rows[name] = MassDistribution(v[0], v[1], Axes(*v[2:5]), Axes(*v[5:8]))
    return MappingProxyType(rows)


# mass, CM, radii of gyration (sag, trans, long), relative moments (sag, trans, long)
MASS_DISTRIBUTION: Mapping[Sex, Mapping[str, MassDistribution]] = MappingProxyType(
    {
        Sex.MALE: _rows(
            """
            6.94  50.02 30.3 31.5 26.1  1.24  1.34  0.92
            6.94  59.76 36.2 37.6 31.2  1.24  1.34  0.92
            43.46 51.38 32.8 30.6 16.9 56.14 48.86 14.90
            15.96 50.66 50.5 32.0 46.5  7.88  3.16  6.68
            16.33 45.02 48.2 38.3 46.8  5.81  3.67  5.48
            11.17 61.15 61.5 55.1 58.7  2.96  2.38  2.70
            2.71  57.72 28.5 26.9 15.8  0.58  0.51  0.18
            1.62  45.74 27.6 26.5 12.1  0.29  0.27  0.06
            0.61  79.00 62.8 51.3 40.1  0.06  0.04  0.02
            14.16 40.95 32.9 32.9 14.9  9.01  9.01  1.85
            4.33  44.59 25.5 24.9 10.3  1.75  1.67  0.29
            1.37  44.15 25.7 24.5 12.4  0.20  0.18  0.05
            """
        ),
        Sex.FEMALE: _rows(
            """
            6.68  48.41 27.1 29.5 26.1  0.97  1.15  0.90
            6.68  58.94 33.0 35.9 31.8  0.97  1.15  0.90
            42.57 49.64 30.7 29.2 14.7 50.39 45.59 11.55
            15.45 50.50 46.6 31.4 44.9  5.79  2.63  5.38
            14.65 45.12 43.3 35.4 41.5  3.84  2.57  3.53
            12.47 49.20 43.3 40.2 44.4  2.56  2.20  2.69
            2.55  57.54 27.8 26.0 14.8  0.50  0.43  0.14
            1.38  45.59 26.1 25.7  9.4  0.22  0.21  0.03
            0.56  74.74 53.1 45.4 33.5  0.03  0.02  0.01
            14.78 36.12 36.9 36.4 16.2  9.08  8.83  1.75
            4.81  44.16 27.1 26.7  9.3  2.19  2.13  0.26
            1.29  40.14 29.9 27.9 13.9  0.20  0.17  0.04
            """
        ),
    }
)
"""Table 2.5 (male) and Table 2.6 (female), keyed by sex then segment name."""


def parse_sex(sex: Sex | str) -> Sex:
    """``Sex`` from an enum member or the strings "female" / "male" (any case)."""
    try:
        return Sex(sex.lower() if isinstance(sex, str) else sex)
    except ValueError:
        raise ValueError(f"sex must be 'female' or 'male', got {sex!r}") from None


def _check_positive(name: str, value: float) -> float:
    is_number = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if not (is_number and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return float(value)


def segment_parameters(
    height_m: float,
    mass_kg: float,
    sex: Sex | str,
    lengths: Optional[Mapping[str, float]] = None,
) -> Mapping[str, SegmentParameters]:
    """Segment parameters of a subject from Tables 2.4-2.6, for every segment in ``SEGMENTS``.

    Length = length% x height (or ``lengths[name]`` in m when given, e.g. measured from
    motion capture), mass = mass% x body mass, CM = CM% x length from the proximal end,
    principal moment about each axis = mass x (radius-of-gyration% x length)^2. Without
    overrides the moments equal the relative moments times ``m h^2`` (unrounded).
    Segments overlap (e.g. "trunk" and its three parts): pick a consistent set.
    """
    height = _check_positive("height_m", height_m)
    mass = _check_positive("mass_kg", mass_kg)
    sex = parse_sex(sex)
    overrides = dict(lengths or {})
    unknown = sorted(set(overrides) - set(SEGMENTS))
    if unknown:
        raise ValueError(f"unknown segment names {unknown}; known: {list(SEGMENTS)}")
    params = {}
    for name in SEGMENTS:
        row = MASS_DISTRIBUTION[sex][name]
        if name in overrides:
            length = _check_positive(f"lengths[{name!r}]", overrides[name])
        else:
            length = SEGMENT_LENGTHS[name].percent(sex) / 100 * height
        seg_mass = row.mass / 100 * mass
        moments = Axes(*(seg_mass * (rg / 100 * length) ** 2 for rg in row.radii_of_gyration))
        params[name] = SegmentParameters(length, seg_mass, row.cm / 100 * length, moments)
    return MappingProxyType(params)
