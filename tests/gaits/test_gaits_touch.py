"""Issue 16 item 1: a knee limit TOUCHED mid-phase (``ocp.hybrid.Phase.touched``,
``problems.gaits.swing_lock.touch_problem``). The table's converged bent-contact failures
next to its 4 km/h 0.8 m -4.3 deg gait graze the swing knee's never-locked limit as the
legs pass: the exact flow strikes it there and the transcription, which has no event
there, is off its own stride (``bench.gaits_exact``). With a phase boundary at the touch
(knee strike (4.6), knee free after it) the transcription is the exact flow.
Checked: the touched phase's margins and validation, a found gait re-simulating within
1e-4 with the touch in the exact flow where the transcription has it, and the detection
of the graze the touch retry (``problems.gaits.touch``) acts on."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bench.gaits_uphill_energy import load_store
from ocp.hybrid import LIMIT_MARGIN_EDGE, Phase, limit_lower_bounds
from ocp.solve import Solution
from ocp.stride import stride
from problems.gaits.judge import RESIM_TOL
from problems.gaits.request import GaitRequest
from problems.gaits.step import LIMIT_MARGIN, step_problem
from problems.gaits.swing_lock import touch_problem
from problems.gaits.touch import graze

REPOSITORY = Path(__file__).resolve().parents[2]
FOUND = REPOSITORY / "results/bench/gaits_exact.npz"
ROWS = REPOSITORY / "results/bench/gaits_exact.json"
FREE, STANCE, SWING = (False, False), (True, False), (False, True)
MODES = ((FREE, FREE), (STANCE, FREE), (STANCE, SWING), (FREE, FREE))


def test_a_touched_phase_starts_on_its_limit_and_keeps_the_margin_elsewhere():
    request = GaitRequest(model="kneed", speed_kmh=4.5, step_length=0.8, slope_deg=-4.3,
                          knee_sequence="bent-contact", method="radau5", nodes=30)
    problem = touch_problem(request, 30, MODES, (0.3, 0.2, 0.2, 0.3))
    assert [p.touched for p in problem.phases] == [(), (), (False, True), ()]
    assert problem.phases[2].struck == (True, True)
    n = [problem.method.n_points(p.intervals) for p in problem.phases]
    swing = [limit_lower_bounds(problem, i, n[i])[:, 1] for i in range(4)]
    # the swing knee is touched by design only at the start of phase 2 (the end of phase 1)
    edge = LIMIT_MARGIN_EDGE * problem.method.points_per_interval + 1
    assert np.all(swing[1][-edge:] == 0.0) and np.all(swing[2][:edge] == 0.0)
    assert np.all(swing[1][:-edge] == LIMIT_MARGIN) and np.all(swing[2][edge:] == LIMIT_MARGIN)
    # bent-contact alone never locks the swing knee: no margin on it anywhere
    plain = touch_problem(request, 30, MODES[:2] + ((STANCE, FREE),) + MODES[3:], (0.3, 0.2, 0.2, 0.3))
    assert all(np.all(limit_lower_bounds(plain, i, n[i])[:, 1] == 0.0) for i in range(4))


def test_a_limit_cannot_be_touched_where_it_is_held():
    with pytest.raises(ValueError, match="touched"):
        Phase((True, False), 4, touched=(True, False))
    with pytest.raises(ValueError, match="touched"):
        Phase((True, False), 4, touched=(True,))


def test_a_touch_gait_re_simulates_within_1e_4_where_the_table_optimum_did_not():
    """4.5 km/h 0.8 m -4.3 deg: the table's bent-contact optimum re-simulates with error
    4.8e-4 (2.0e-4 on 81 intervals: not discretisation), with the touch 1.0e-7; the exact
    flow's swing-knee strike is at the transcription's touch."""
    found = load_store(FOUND)["4.5_0.8_-4.3"]
    rows = {r["variant"]: r for r in json.loads(ROWS.read_text())["rows"] if r["point"] == [4.5, 0.8, -4.3]}
    assert rows["table"]["transcription_error"] > RESIM_TOL and rows["table-finer"]["transcription_error"] > RESIM_TOL
    assert rows["touch"]["verdict"] == "solved"
    model = GaitRequest(model="kneed", speed_kmh=4.5, step_length=0.8, slope_deg=-4.3).build_model()
    step = stride(model, found["x_ocp"], found["p"], t_max=3.0)
    assert np.max(np.abs(step.x_plus - found["x_ocp"])) <= RESIM_TOL
    assert abs(step.period - found["phase_ends"][-1]) <= 1e-6
    assert abs(step.step_length - 0.8) <= 1e-3 * 0.8
    events = [(e.kind, e.time) for e in step.trajectory.events]
    assert [k for k, _ in events] == ["limit:stance_knee", "limit:swing_knee", "release:stance_knee", "heel_strike"]
    assert np.allclose([t for _, t in events], found["phase_ends"][[0, 1, 2, 3]], atol=1e-4)


def _stored_solution(entry: dict):
    """The minimal solution values ``problems.gaits.touch.graze`` reads."""
    ends = np.asarray(entry["phase_ends"])
    values = {"X0": np.asarray(entry["x_ocp"])[None, :], "P": np.asarray(entry["p"])[None, :]}
    values.update({f"T{i}": np.array([[d]]) for i, d in enumerate(np.diff(np.concatenate([[0.0], ends])))})
    return Solution(success=True, status="stored", cost=0.0, iterations=0, wall_time=0.0,
                    constraint_violation=0.0, values=values, w=np.asarray(entry["w"]), lam_g=np.zeros(0),
                    lam_x=np.zeros(0))


def test_graze_finds_the_swing_knee_strike_the_table_optimum_lacks_and_none_in_the_touch_gait():
    found = load_store(FOUND)
    request = GaitRequest(model="kneed", speed_kmh=4.5, step_length=0.8, slope_deg=-4.3,
                          knee_sequence="bent-contact", method="radau5", nodes=54)
    model = request.build_model()
    table = step_problem(request, model, 54)
    assert graze(model, table, _stored_solution(found["table/4.5_0.8_-4.3"])) == 1   # the swing knee
    entry = found["4.5_0.8_-4.3"]
    modes = tuple(tuple(tuple(bool(b) for b in m) for m in mode) for mode in entry["modes"])
    touched = touch_problem(request, 54, modes, list(entry["fractions"]))
    assert graze(model, touched, _stored_solution(entry)) is None


@pytest.mark.xfail(strict=True, reason=(
    "issue 16 items 2/5: no thesis-family gait at +4.3 deg with the touch (results/bench/gaits_thesis_gains.json, "
    "python -m bench.gaits_thesis_gains): at 5 km/h 0.7/0.8 m the touch optima under RELAXED bounds converge "
    "(cost 0.2008/0.2238, kK1 -4.38/-2.89, dK1 -0.18/-0.19) but re-simulate with error 3.2e-2/2.5e-2: their free-knee "
    "phases grow state errors at 78-90 1/s (downhill gaits that solve: 18-27 1/s), the negative stance-knee gains "
    "buckle the free stance knee (errors 5.2e-5 at the release -> 2.6e-2 at the heel strike); with every gain signed "
    "and under the walker's bounds no convergence in 12-20 s"))
def test_a_thesis_family_gait_walks_at_plus_4_3_with_the_touch():
    rows = json.loads((REPOSITORY / "results/bench/gaits_thesis_gains.json").read_text())["rows"]
    assert any(r["point"][2] == 4.3 and r.get("verdict") == "solved" for r in rows)


def test_the_cli_option_reaches_find_gait(monkeypatch):
    from problems.gaits import cyclic
    assert cyclic.parser().parse_args(["--touch"]).touch and not cyclic.parser().parse_args([]).touch
    seen = {}
    monkeypatch.setattr(cyclic, "find_gait", lambda *a, **k: seen.update(k))
    cyclic._find(GaitRequest(model="kneed"), None, None, None, True, True)
    assert seen["touch"] is True


def test_a_touch_gait_survives_pickling_with_its_phases():
    """Table and CLI workers return gaits from other processes: a touch gait's problem
    (phases that its request alone does not give) must come back with them."""
    import pickle

    from ocp.hybrid import build_step_nlp
    from problems.gaits.judge import judge

    entry = load_store(FOUND)["4.5_0.8_-4.3"]
    request = GaitRequest(model="kneed", speed_kmh=4.5, step_length=0.8, slope_deg=-4.3,
                          knee_sequence="bent-contact", method="radau5", nodes=54)
    model = request.build_model()
    modes = tuple(tuple(tuple(bool(b) for b in m) for m in mode) for mode in entry["modes"])
    problem = touch_problem(request, 54, modes, list(entry["fractions"]))
    nlp = build_step_nlp(problem)
    values = dict(nlp.layout.unpack(entry["w"]))
    values["duration"] = np.array([[entry["phase_ends"][-1]]])
    values["step_length"] = np.array([[0.8]])
    solution = Solution(success=True, status="stored", cost=0.0, iterations=0, wall_time=0.0,
                        constraint_violation=0.0, values=values, w=np.asarray(entry["w"]),
                        lam_g=np.zeros(0), lam_x=np.zeros(0))
    gait = judge(request, model, problem, solution)
    assert gait.status == "solved"
    back = pickle.loads(pickle.dumps(gait))
    assert back.problem.phases == problem.phases and back.states.shape == gait.states.shape
