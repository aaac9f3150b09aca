"""Gait stability (issue 16 item 5): the Floquet multipliers by two methods, which motion
makes the efficient Kneed Walker gaits unstable, and the most-stable-within-budget search.

The level 5 km/h, 0.7 m gait of the committed KW table (knee sequence 'free', its exact
initial state and controls copied below from results/gaits/kneed/gait_slope_+0.0.h5 of
26355f3) is the case study: max |multiplier| ~210.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynamics.walkers import AnthropomorphicParams, AnthropomorphicWalker, KneedWalker
from ocp.stride import stride_jacobian
from problems.gaits.limit_cycles import horizon, newton_cycle
from problems.gaits.request import GaitRequest
from problems.gaits.stability import KNEED_TO_JOINTS, pre_impact_vector, stride_modes
from problems.gaits.stable_search import max_multiplier, most_stable_within_budget

HORIZON = horizon(0.504)
GARCIA = AnthropomorphicParams(foot_radius=0.0, leg_com=0.0, leg_mass=1e-7, leg_inertia=0.0, torso_inertia=0.0,
                               torso_mass=1.0, slope=-0.009, gravity=1.0)
GARCIA_X0 = np.array([0.20031089, -0.20031089, -0.19983248, -0.18401])
FREE_X0 = np.array([-0.2690856902539465, 0.34437774607173455, 0.16054976097402246, -0.2314698630847852,
                    -0.6682739867327551, 0.023201094394657517, 2.9069370167055464, -5.278782593866191,
                    -1.5941261267086373, -0.7482576100032238])
FREE_CONTROLS = {"kK1": 0.06946048583760227, "dK1": 1.3522281848701676e-10, "kK2": 0.2571362223478071,
                 "dK2": 0.10000116350711954, "phi0K2": 0.37396309298264724, "kH": 0.8343133041936045,
                 "kTo": 0.6484504844557355, "phi0To": 0.9999999776641892, "dTo": 4.4990074601459025e-10,
                 "iota": 0.00549257247562222}


@pytest.fixture(scope="module")
def garcia_cycle():
    model = AnthropomorphicWalker(GARCIA)
    x, _, residual = newton_cycle(model, GARCIA_X0, np.zeros(2), t_max=20.0)
    assert residual < 1e-10
    return model, x


@pytest.fixture(scope="module")
def free_cycle():
    model = KneedWalker()
    p = model.control_vector(FREE_CONTROLS)
    x, s, residual = newton_cycle(model, FREE_X0, p, **HORIZON)
    assert residual < 1e-9 and [e.kind for e in s.trajectory.events] == ["heel_strike"]
    return model, x, p


@pytest.fixture(scope="module")
def free_modes(free_cycle):
    """The stride-map modes of the free cycle (shared by the two tests that read them)."""
    model, x, p = free_cycle
    return stride_modes(model, x, p, **HORIZON)


def test_sensitivity_jacobian_matches_central_differences_on_garcias_walker(garcia_cycle):
    """Two methods, one stride-map Jacobian: the variational equation with the heel-strike
    saltation matrix against central differences of 8 re-simulations; both give Garcia's
    multiplier pair 0.589 and the flow direction's 0."""
    model, x = garcia_cycle
    by_differences = stride_jacobian(model, x, np.zeros(2), method="differences", t_max=20.0)
    by_sensitivity = stride_jacobian(model, x, np.zeros(2), method="sensitivity", t_max=20.0)
    np.testing.assert_allclose(by_sensitivity, by_differences, atol=1e-6 * np.abs(by_differences).max())
    for jacobian in (by_differences, by_sensitivity):
        magnitudes = np.sort(np.abs(np.linalg.eigvals(jacobian)))[::-1]
        assert magnitudes[:2] == pytest.approx([0.589, 0.589], abs=0.01) and magnitudes[2] < 1e-6


@pytest.mark.slow
def test_central_differences_converge_to_the_sensitivity_jacobian_on_a_kneed_gait(free_cycle):
    """The same cross-check on the 10-state Kneed Walker cycle, whose Jacobian has entries
    ~1e4: central differences converge to the sensitivity Jacobian at their order 2
    (measured: relative error 2.8e-5 at step 1e-6, 2.9e-7 at 1e-7), and the dominant
    multiplier (~214) agrees to 1e-6 relative at the smaller step."""
    model, x, p = free_cycle
    by_sensitivity = stride_jacobian(model, x, p, method="sensitivity", **HORIZON)
    scale = np.abs(by_sensitivity).max()
    coarse, fine = (stride_jacobian(model, x, p, method="differences", step=h, **HORIZON) for h in (1e-6, 1e-7))
    errors = [np.abs(j - by_sensitivity).max() / scale for j in (coarse, fine)]
    assert errors[1] < 1e-6 and errors[0] / errors[1] > 50, errors
    top = [np.max(np.abs(np.linalg.eigvals(j))) for j in (fine, by_sensitivity)]
    assert top[0] == pytest.approx(top[1], rel=1e-6) and top[1] > 100


@pytest.mark.slow
def test_the_balanced_stance_knee_is_what_grows(free_cycle, free_modes):
    """Every unstable mode of the efficient 'free' gait is, just before heel strike, mostly
    stance-knee flexion (> 60 % of the squared norm in joint coordinates); just after
    heel strike (legs relabelled) it is the new swing knee, the same physical knee."""
    model, x, p = free_cycle
    unstable = [m for m in free_modes if abs(m.multiplier) > 1.0]
    assert abs(unstable[0].multiplier) > 100 and len(unstable) >= 3
    stance_knee, swing_knee = 2, 4
    for mode in unstable:
        before = type(mode)(mode.multiplier, pre_impact_vector(model, x, p, mode, **HORIZON))
        assert before.joint_shares(KNEED_TO_JOINTS)[stance_knee] > 0.6
        assert mode.joint_shares(KNEED_TO_JOINTS)[swing_knee] > 0.4


@pytest.mark.slow
def test_stiffer_stance_knee_spring_stabilises_the_knee_mode(free_cycle, free_modes):
    """Raising kK1 by half (0.069 -> 0.104, other controls the same) and running Newton on
    the stride map from the optimum's cycle lands on another, shorter cycle (0.57 m in
    0.389 s) whose largest multiplier is ~10 instead of ~214. Not a continuous change:
    at +10 % Newton finds no cycle near the optimum (``python -m problems.gaits.stability``
    gain scan), doubling kK1 neither - the optimum sits where small gain changes destroy
    its cycle."""
    model, x, p = free_cycle
    base = max(abs(m.multiplier) for m in free_modes)
    stiff = model.control_vector({**FREE_CONTROLS, "kK1": 1.5 * FREE_CONTROLS["kK1"]})
    x_stiff, _, residual = newton_cycle(model, x, stiff, **HORIZON)
    assert residual < 1e-9
    assert max(abs(m.multiplier) for m in stride_modes(model, x_stiff, stiff, **HORIZON)) < 0.1 * base


@pytest.mark.slow
def test_most_stable_gait_within_budget_is_within_budget_and_no_less_stable():
    """A short search (2 inner solves over kTo, knee sequence free, 5 km/h 0.7 m +4.3 deg,
    Radau-5 on 54 intervals) from the committed free-family table's stored optimum
    (``table_start``, as the CLI starts; a cold start of the optimum cost 2 of the 4 min
    this test took): the result is solved, costs at most (1 + b) times the optimum and its
    max |multiplier| is at most the optimum's; the optimum is the first trial and a trial
    over budget is marked so."""
    from pathlib import Path

    from problems.gaits.stable_search import table_start

    free_table = Path(__file__).resolve().parents[2] / "results" / "gaits" / "kneed_free" / "table.csv"
    request = GaitRequest(model="kneed", slope_deg=4.3, speed_kmh=5.0, step_length=0.7, knee_sequence="free",
                          nodes=54, method="radau5")
    text, start = table_start(str(free_table), request)
    assert start is not None, text
    result = most_stable_within_budget(request, budget=0.2, gains=("kTo",), evaluations=2, start=start)
    assert result.best.status == "solved"
    assert result.best.solution.cost <= 1.2 * result.optimum.solution.cost * (1 + 1e-9)
    assert max_multiplier(result.best) <= max_multiplier(result.optimum)
    assert result.trials[0].cost == pytest.approx(result.optimum.solution.cost)
    assert math.isfinite(result.trials[0].max_multiplier) and len(result.trials) == 3
    for trial in result.trials:
        assert trial.within_budget == (trial.cost <= 1.2 * result.optimum.solution.cost)


def test_survey_lines_split_by_knee_sequence():
    """The survey's summary per knee sequence: unstable count, median multiplier, the
    stance knee's and the torso's shares in the unstable modes (synthetic rows)."""
    from problems.gaits.stability import KNEED_JOINTS, survey_lines

    def row(sequence, multiplier, knee, torso):
        shares = {name: 0.0 for name in KNEED_JOINTS}
        shares.update({KNEED_JOINTS[2]: knee, KNEED_JOINTS[0]: torso, KNEED_JOINTS[3]: 1 - knee - torso})
        return {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0, "knee_sequence": sequence, "kK1": 0.1,
                "kTo": 1.0, "dTo": 0.1, "residual": 0.0, "max_multiplier": multiplier, "pre_impact_joint_shares": shares}

    lines = survey_lines([row("strike-release", 0.9, 0.2, 0.1), row("strike-release", 1.5, 0.6, 0.0),
                          row("strike-release", 2.5, 0.7, 0.02), row("bent-contact", 3.0, 0.5, 0.1)])
    assert "strike-release: 2 of 3 unstable, max |multiplier| median 1.5; unstable modes before heel strike: " \
           "stance knee median 65 % (range 60-70 %), torso median 1 %" in lines
    assert lines[-2].startswith("bent-contact: 1 of 1 unstable")


def test_stable_search_table_start_choices(tmp_path):
    """--table none: cold; a missing file other than the default: bad input; the default
    table missing (e.g. another working directory): cold."""
    from problems.gaits.stable_search import DEFAULT_TABLE, table_start

    request = GaitRequest(model="kneed", speed_kmh=5.0, step_length=0.7, knee_sequence="strike-release")
    assert table_start("none", request) == ("cold start", None)
    with pytest.raises(ValueError, match="no such file"):
        table_start(str(tmp_path / "missing.csv"), request)
    if not DEFAULT_TABLE.exists():
        assert table_start(str(DEFAULT_TABLE), request) == ("cold start", None)
