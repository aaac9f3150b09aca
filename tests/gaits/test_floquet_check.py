"""Issue 16 item 5, the multipliers' cross-check (problems.gaits.floquet_check) where the
answer is known: on Garcia's simplest walker (stable pair |0.589|, SPEC §2) the stride
map is smooth, so forward, backward and central differences converge to the sensitivity
Jacobian, and iterating the map shrinks a perturbation by 0.589 per step."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker
from problems.gaits.floquet_check import difference_sweep, power_iteration
from problems.gaits.limit_cycles import newton_cycle

GARCIA = AnthropomorphicParams(foot_radius=0.0, leg_com=0.0, leg_mass=1e-7, leg_inertia=0.0, torso_inertia=0.0,
                               torso_mass=1.0, slope=-0.009, gravity=1.0)
GARCIA_X0 = np.array([0.20031089, -0.20031089, -0.19983248, -0.18401])


@pytest.fixture(scope="module")
def garcia():
    model = AnthropomorphicWalker(GARCIA)
    x, _, residual = newton_cycle(model, GARCIA_X0, np.zeros(2), t_max=20.0)
    assert residual < 1e-10
    return model, x


def test_differences_converge_to_the_sensitivities_on_a_smooth_stride_map(garcia):
    model, x = garcia
    result = difference_sweep(model, x, np.zeros(2), steps=(1e-4, 1e-6), t_max=20.0)
    assert result["sensitivity_max_multiplier"] == pytest.approx(0.589, abs=1e-3)
    coarse, fine = result["sweep"]
    assert not coarse["other_event_sequence"] and not fine["other_event_sequence"]
    # one-sided: order 1 in the step; central: order 2, down to the integrator's tolerance
    for side in ("forward", "backward"):                   # 100x smaller step, ~100x smaller error
        assert fine[f"{side}_relative_distance"] < 3e-4
        assert 30 < coarse[f"{side}_relative_distance"] / fine[f"{side}_relative_distance"] < 300
    assert fine["central_relative_distance"] < 1e-6
    for name in ("forward", "backward", "central"):
        assert fine[f"{name}_max_multiplier"] == pytest.approx(result["sensitivity_max_multiplier"], rel=1e-4)


def test_iterating_the_stride_map_shrinks_a_perturbation_by_the_largest_multiplier(garcia):
    model, x = garcia
    run = power_iteration(model, x, np.zeros(2), size=1e-6, iterations=25, t_max=20.0)
    # the norm ratio alone oscillates (a complex pair): the two-term recurrence fit finds |0.589|
    assert run["estimate"] == pytest.approx(0.589, abs=2e-3)
    assert len(run["ratios"]) == 25 and len(run["pre_impact_direction"]) == 4


def test_survey_summary_compares_growth_with_the_recomputed_sensitivity():
    from problems.gaits.floquet_check import survey_line, survey_summary
    from problems.gaits.stability import KNEED_JOINTS

    shares = dict(zip(KNEED_JOINTS, (0.0, 0.1, 0.6, 0.3, 0.0)))
    rows = [{"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": -2.15, "knee_sequence": "strike-release",
             "table_max_floquet": 3.745, "sensitivity_now": 1.62, "growth": 1.624, "pre_impact_joint_shares": shares},
            {"speed_kmh": 7.0, "step_length_m": 0.7, "slope_deg": 0.0, "knee_sequence": "strike-release",
             "table_max_floquet": 0.81, "sensitivity_now": 0.81, "growth": 0.8111, "pre_impact_joint_shares": shares},
            {"speed_kmh": 5.0, "step_length_m": 0.5, "slope_deg": -2.15, "knee_sequence": "strike-release",
             "table_max_floquet": 1.58, "sensitivity_now": float("nan"), "reason": "no heel strike"}]
    lines = survey_summary(rows)
    assert lines[0].startswith("2 of 3 surveyed gaits iterated (1 fell")
    assert "stable by growth 1, by the table's sensitivity value 1" in lines[0]
    assert lines[1].startswith("sensitivity recomputed by the current code (2 of 2): stable 1; verdict as by growth on 2")
    assert "within 5 % on 2" in lines[1]
    assert "sensitivity now 1.62" in survey_line(rows[0]) and "sensitivity now nan" in survey_line(rows[2])
