"""Consistency of the printed anthropometric tables and of segment_parameters.

Tolerances come from the printed precision: a value printed with two decimals is within
0.005 of the unrounded one. Where a check combines several rounded inputs, the unrounded
inputs are allowed anywhere in their rounding intervals (the extreme combinations are
evaluated at the corners of that box, the expressions being monotone in each input there).
"""

import itertools
import math

import pytest

from dynamics import anthropometry as an
from dynamics.anthropometry import MASS_DISTRIBUTION, SEGMENT_LENGTHS, SEGMENTS, Sex

AXES = ("sagittal", "transverse", "longitudinal")
HALF_UNIT = 0.005  # half a unit of the last printed digit of two-decimal numbers


def recomputed_relative_moment(sex: Sex, segment: str, axis: int) -> float:
    """1e4 * mass_frac * (rg_frac * length_frac)^2 from the printed inputs."""
    row = MASS_DISTRIBUTION[sex][segment]
    length = SEGMENT_LENGTHS[segment].percent(sex) / 100
    return row.mass / 100 * (row.radii_of_gyration[axis] / 100 * length) ** 2 / an.RELATIVE_MOMENT_UNIT


@pytest.mark.parametrize("sex", list(Sex))
@pytest.mark.parametrize("segment", SEGMENTS)
@pytest.mark.parametrize("axis", range(3), ids=AXES)
def test_printed_relative_moments_reproduce_to_printed_precision(sex, segment, axis):
    printed = MASS_DISTRIBUTION[sex][segment].relative_moments[axis]
    assert abs(recomputed_relative_moment(sex, segment, axis) - printed) <= HALF_UNIT


# 14 segments: head (with neck), trunk, and both sides of upper arm, forearm, hand, thigh,
# shank, foot; 16 segments: the trunk split in three; 12 parts (thesis ch. 5): pelvis =
# lower trunk, thorax with head = head + upper + mid trunk, forearms including the hands.
LIMBS = ("upper_arm", "forearm", "hand", "thigh", "shank", "foot")
BODIES = {
    "14 segments": ("head", "trunk") + 2 * LIMBS,
    "16 segments": ("head", "upper_trunk", "mid_trunk", "lower_trunk") + 2 * LIMBS,
    "12 parts": ("lower_trunk", "head", "upper_trunk", "mid_trunk") + 2 * LIMBS,
}


@pytest.mark.parametrize("sex", list(Sex))
@pytest.mark.parametrize("body", BODIES)
def test_mass_fractions_of_a_whole_body_sum_to_100_percent(sex, body):
    total = sum(MASS_DISTRIBUTION[sex][s].mass for s in BODIES[body])
    # printed sums: 100.00 (male), 99.99 (female, rounding of the 14 entries)
    assert abs(total - 100) <= 0.01 + 1e-9


def _corners(values: dict[str, float], half_widths: dict[str, float]):
    for signs in itertools.product((-1, 1), repeat=len(values)):
        yield {k: v + s * half_widths[k] for (k, v), s in zip(values.items(), signs)}


def _range(f, values, half_widths) -> tuple[float, float]:
    results = [f(**c) for c in _corners(values, half_widths)]
    return min(results), max(results)


@pytest.mark.parametrize("sex", list(Sex))
@pytest.mark.parametrize("column", ["cm", 0, 1, 2], ids=["cm"] + list(AXES))
def test_head_and_head_with_neck_describe_the_same_mass(sex, column):
    """A CM position or radius of gyration, rescaled from vertex-gonion to vertex-cervicale."""
    head, head_neck = MASS_DISTRIBUTION[sex]["head"], MASS_DISTRIBUTION[sex]["head_neck"]
    assert head.mass == head_neck.mass and head.relative_moments == head_neck.relative_moments

    def pick(row):
        return row.cm if column == "cm" else row.radii_of_gyration[column]

    width = 0.005 if column == "cm" else 0.05  # CM printed with 2 decimals, radii with 1
    values = {
        "p": pick(head),
        "lh": SEGMENT_LENGTHS["head"].percent(sex),
        "lhn": SEGMENT_LENGTHS["head_neck"].percent(sex),
    }
    low, high = _range(lambda p, lh, lhn: p * lh / lhn, values, {"p": width, "lh": 0.005, "lhn": 0.005})
    assert low - width <= pick(head_neck) <= high + width


@pytest.mark.parametrize("sex", list(Sex))
def test_trunk_parts_sum_to_the_trunk(sex):
    parts = ("upper_trunk", "mid_trunk", "lower_trunk")
    rows = MASS_DISTRIBUTION[sex]
    assert sum(rows[p].mass for p in parts) == pytest.approx(rows["trunk"].mass, abs=1e-9)
    lengths = sum(SEGMENT_LENGTHS[p].percent(sex) for p in parts)
    assert abs(lengths - SEGMENT_LENGTHS["trunk"].percent(sex)) <= 4 * HALF_UNIT


def _composite_trunk_cm(sex: Sex) -> tuple[float, float]:
    """Range of the trunk CM (% of trunk length from the cervicale) implied by its parts."""
    rows = MASS_DISTRIBUTION[sex]
    parts = ("upper_trunk", "mid_trunk", "lower_trunk")
    values = {f"m{i}": rows[p].mass for i, p in enumerate(parts)}
    values |= {f"c{i}": rows[p].cm for i, p in enumerate(parts)}
    values |= {f"l{i}": SEGMENT_LENGTHS[p].percent(sex) for i, p in enumerate(parts)}
    values["lt"] = SEGMENT_LENGTHS["trunk"].percent(sex)

    def cm(m0, m1, m2, c0, c1, c2, l0, l1, l2, lt):
        positions = (c0 / 100 * l0, l0 + c1 / 100 * l1, l0 + l1 + c2 / 100 * l2)
        return 100 * sum(m * p for m, p in zip((m0, m1, m2), positions)) / (m0 + m1 + m2) / lt

    return _range(cm, values, dict.fromkeys(values, HALF_UNIT))


def test_trunk_cm_from_its_parts_female_consistent_male_off_as_documented():
    low, high = _composite_trunk_cm(Sex.FEMALE)
    assert low - HALF_UNIT <= MASS_DISTRIBUTION[Sex.FEMALE]["trunk"].cm <= high + HALF_UNIT
    # male: the parts put the CM at ~51.89 %, the table says 51.38 % (module docstring)
    low, high = _composite_trunk_cm(Sex.MALE)
    printed = MASS_DISTRIBUTION[Sex.MALE]["trunk"].cm
    assert 0.4 < low - printed and high - printed < 0.6


def test_body_size_percentiles_increase():
    for size in an.BODY_SIZE.values():
        assert list(size.mass_kg) == sorted(size.mass_kg) and list(size.height_m) == sorted(size.height_m)
    assert an.BODY_SIZE[Sex.MALE].height_m[1] == 1.76 and an.BODY_SIZE[Sex.FEMALE].mass_kg[1] == 59.85


@pytest.mark.parametrize("sex", list(Sex))
def test_segment_parameters_match_the_tables(sex):
    size = an.BODY_SIZE[sex]
    height, mass = size.height_m[1], size.mass_kg[1]
    params = an.segment_parameters(height, mass, sex.value.upper())
    assert tuple(params) == SEGMENTS
    for name, p in params.items():
        row = MASS_DISTRIBUTION[sex][name]
        assert p.length == pytest.approx(SEGMENT_LENGTHS[name].percent(sex) / 100 * height, rel=1e-14)
        assert p.mass == pytest.approx(row.mass / 100 * mass, rel=1e-14)
        assert p.cm_from_proximal == pytest.approx(row.cm / 100 * p.length, rel=1e-14)
        for moment, printed in zip(p.moments, row.relative_moments):
            assert abs(moment / (mass * height**2) / an.RELATIVE_MOMENT_UNIT - printed) <= HALF_UNIT


@pytest.mark.parametrize("sex", ["female", "male"])
def test_segment_parameters_scale_with_height_and_mass(sex):
    base = an.segment_parameters(1.7, 65.0, sex)
    k_h, k_m = 1.13, 0.82
    scaled = an.segment_parameters(1.7 * k_h, 65.0 * k_m, sex)
    for name in SEGMENTS:
        b, s = base[name], scaled[name]
        assert s.length == pytest.approx(k_h * b.length, rel=1e-14)
        assert s.cm_from_proximal == pytest.approx(k_h * b.cm_from_proximal, rel=1e-14)
        assert s.mass == pytest.approx(k_m * b.mass, rel=1e-14)
        assert s.moments == pytest.approx(tuple(k_m * k_h**2 * m for m in b.moments), rel=1e-14)


def test_measured_lengths_override_the_table():
    base = an.segment_parameters(1.8, 75.0, Sex.MALE)
    measured = an.segment_parameters(1.8, 75.0, Sex.MALE, lengths={"thigh": 0.5, "foot": 0.25})
    for name in SEGMENTS:
        if name in ("thigh", "foot"):
            continue
        assert measured[name] == base[name]
    for name, length in (("thigh", 0.5), ("foot", 0.25)):
        m, b = measured[name], base[name]
        assert m.length == length and m.mass == b.mass
        assert m.cm_from_proximal == pytest.approx(b.cm_from_proximal * length / b.length, rel=1e-14)
        assert m.moments == pytest.approx(tuple(x * (length / b.length) ** 2 for x in b.moments), rel=1e-14)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"height_m": 0.0}, "height_m"),
        ({"height_m": -1.7}, "height_m"),
        ({"height_m": math.nan}, "height_m"),
        ({"height_m": math.inf}, "height_m"),
        ({"mass_kg": 0.0}, "mass_kg"),
        ({"mass_kg": math.nan}, "mass_kg"),
        ({"mass_kg": "70"}, "mass_kg"),
        ({"sex": "other"}, "sex"),
        ({"sex": None}, "sex"),
        ({"lengths": {"tail": 0.3}}, "unknown segment"),
        ({"lengths": {"thigh": -0.4}}, "thigh"),
        ({"lengths": {"thigh": math.nan}}, "thigh"),
    ],
)
def test_invalid_arguments_raise_clear_errors(kwargs, message):
    args = {"height_m": 1.7, "mass_kg": 70.0, "sex": "female"} | kwargs
    with pytest.raises(ValueError, match=message):
        an.segment_parameters(**args)


def test_tables_are_read_only():
    with pytest.raises(TypeError):
        MASS_DISTRIBUTION[Sex.MALE]["thigh"] = None  # type: ignore[index]
    with pytest.raises(AttributeError):
        SEGMENT_LENGTHS["thigh"].male = 25.0  # type: ignore[misc]
