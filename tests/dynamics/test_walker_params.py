"""Walker parameter dataclasses: thesis defaults, overrides, clear errors for bad values."""

import math

import pytest

from dynamics.walkers import AnthropomorphicParams, KneedParams
from dynamics.walkers.params import pendulum_period, time_scale, with_overrides


def test_defaults_are_the_thesis_values_and_masses_sum_to_one():
    aw = AnthropomorphicParams()
    assert (aw.leg_length, aw.leg_com, aw.foot_radius) == (1.0, 0.645, 0.3)
    assert aw.torso_mass + 2 * aw.leg_mass == pytest.approx(1.0)
    kw = KneedParams()
    assert kw.torso_mass + 2 * (kw.thigh_mass + kw.shank_mass) == pytest.approx(1.0)
    assert kw.leg_length == pytest.approx(1.0)


def test_overrides_replace_fields_and_reject_unknown_names():
    assert with_overrides(AnthropomorphicParams(), {"foot_radius": 0}).foot_radius == 0.0
    with pytest.raises(ValueError, match="unknown parameter"):
        with_overrides(KneedParams(), {"knee_radius": 1.0})


@pytest.mark.parametrize("make,message", [
    (lambda: AnthropomorphicParams(leg_mass=0.0), "leg_mass must be positive"),
    (lambda: AnthropomorphicParams(foot_radius=1.5), "smaller than leg_length"),
    (lambda: KneedParams(thigh_inertia=-1.0), "non-negative"),
    (lambda: KneedParams(gravity=math.nan), "finite number"),
    (lambda: KneedParams(slope=1.0), "within"),
])
def test_impossible_parameters_raise(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_time_scale_is_sqrt_leg_over_gravity_in_any_units():
    """g = L = 1 (Garcia's units) gives time unit 1 and pendulum period 2 pi; SI human
    scale (L = 1 m, g = 9.81) gives 0.319 s and 2.006 s; scaling L and g together keeps it."""
    garcia = AnthropomorphicParams(gravity=1.0, foot_radius=0.0)
    assert time_scale(garcia) == pytest.approx(1.0)
    assert pendulum_period(garcia) == pytest.approx(2 * math.pi)
    assert time_scale(KneedParams()) == pytest.approx(math.sqrt(1.0 / 9.81))
    assert pendulum_period(KneedParams()) == pytest.approx(2.006, abs=1e-3)
    assert pendulum_period(AnthropomorphicParams(leg_length=2.0, gravity=2.0, foot_radius=0.3)) == pytest.approx(2 * math.pi)
