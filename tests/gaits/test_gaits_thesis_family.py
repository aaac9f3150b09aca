"""Issue 16 item 5: the thesis's Kneed Walker gait family as a knee-sequence setting.

``thesis`` is a preference order (strike-release where it is solved, else bent-contact,
the heel strike on a bent knee of Fig. 4.2 uphill); the bent-contact initial guess
strikes on a bent knee and is periodic in the knee bends; a table point judges the
candidates in that order, searches a candidate cold when the neighbour holds no iterate
of it, records every candidate's start and outcome, and stops trying once the point's
wall-time budget is spent. The searches are replaced by stand-ins (no IPOPT), so the
test checks the point's logic, not the NLP."""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest

from ocp.solve import Solution
from problems.gaits import table_points
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem
from problems.gaits.table_points import TableConfig, pack_payload, solve_point
from problems.gaits.walkers import BENT_CONTACT_GUESS_RAD, KNEE_SEQUENCES, THESIS, THESIS_CANDIDATES, walker_task

POINT = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 4.3}
NEIGHBOUR = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 2.15}


def test_thesis_setting_is_strike_release_then_bent_contact():
    kw = walker_task("kneed")
    assert kw.default_knee_sequence == THESIS
    assert kw.candidates(THESIS) == THESIS_CANDIDATES == ("strike-release", "bent-contact")
    assert kw.first_solved_wins(THESIS) and not kw.first_solved_wins("auto")
    modes = [m for m, _ in KNEE_SEQUENCES["bent-contact"]]
    # stance knee free at heel strike, locked later; swing knee free at the next heel strike
    assert modes[0][0] is False and any(stance for stance, _ in modes) and modes[-1][1] is False


def test_bent_contact_guess_strikes_on_a_bent_knee_periodically():
    request = GaitRequest(model="kneed", speed_kmh=5.0, step_length=0.7, knee_sequence="bent-contact", nodes=30)
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    guess = request.walker.state_guess(model, problem, "bent-contact", 0.7, 0.5)
    first, last = np.asarray(guess["X0"]), np.asarray(guess[f"X{len(problem.phases) - 1}"])
    stance_bend_at_contact = first[0, 1] - first[0, 2]
    swing_bend_at_contact = last[-1, 3] - last[-1, 4]
    assert stance_bend_at_contact == pytest.approx(BENT_CONTACT_GUESS_RAD)
    assert swing_bend_at_contact == pytest.approx(BENT_CONTACT_GUESS_RAD)
    locked = np.asarray(guess["X1"])
    np.testing.assert_allclose(locked[:, 1] - locked[:, 2], 0.0, atol=1e-15)  # held at its limit


@dataclasses.dataclass
class _Verdict:
    request: GaitRequest
    status: str
    reason: str
    solution: Solution


def _solution(cost: float, success: bool = True) -> Solution:
    return Solution(success, "Solve_Succeeded" if success else "Infeasible_Problem_Detected", cost, 10, 0.1, 0.0,
                    {}, np.full(3, cost), np.zeros(0), np.zeros(0))


@pytest.fixture
def stand_ins(monkeypatch):
    """search/judge/gait_row stand-ins: strike-release infeasible, bent-contact solved;
    records what each search was given."""
    calls = []

    def search(candidate, w, warm_request, options, cold_fallback, refinements, warm_duals=None):
        calls.append((candidate.knee_sequence, None if w is None else w.copy(), cold_fallback,
                      options.extra["max_wall_time"], candidate.slope_deg, warm_duals))
        return candidate, None, None, _solution(0.3 if candidate.knee_sequence == "bent-contact" else 0.1,
                                                success=candidate.knee_sequence == "bent-contact")

    def judge(request, model, problem, solution):
        status = "solved" if solution.success else "failed"
        return _Verdict(request, status, "" if solution.success else "NLP not solved", solution)

    monkeypatch.setattr(table_points, "search", search)
    monkeypatch.setattr(table_points, "judge", judge)
    monkeypatch.setattr(table_points, "Gait", _Verdict)
    monkeypatch.setattr(table_points, "best_gait", lambda gaits: next(
        (g for g in gaits if g.status == "solved"), gaits[0]))
    monkeypatch.setattr(table_points, "gait_row", lambda gait, model: {"status": gait.status, "cost": gait.solution.cost})
    return calls


def test_thesis_point_falls_back_to_bent_contact_cold_and_records_evidence(stand_ins):
    config = TableConfig("kneed", "radau5", 54, THESIS, max_point_s=120.0)
    warm = pack_payload(NEIGHBOUR, [_solution(0.05)])  # the neighbour: strike-release only
    row, payload = solve_point(config, POINT, warm)
    assert [c[0] for c in stand_ins] == ["strike-release", "bent-contact"]
    assert stand_ins[0][1] is not None and not stand_ins[0][2]  # warm from the neighbour's iterate
    assert stand_ins[1][1] is None and stand_ins[1][2]          # no iterate: cold
    assert stand_ins[0][3] == pytest.approx(60.0, abs=1.0)     # half the budget for the first of two
    assert 60.0 <= stand_ins[1][3] <= 120.0                    # the rest for the last
    assert row["status"] == "solved" and row["knee_sequence"] == "bent-contact"
    assert row["candidates"] == "strike-release:failed:0.1 bent-contact:solved:0.3"
    assert row["evidence"].startswith("strike-release warm from (5 km/h, 0.7 m, 2.15 deg): failed (NLP not solved)")
    assert "bent-contact cold: solved, cost 0.3" in row["evidence"]
    assert payload is not None


def test_thesis_point_stops_at_the_first_solved_sequence(stand_ins, monkeypatch):
    original = table_points.search

    def strike_release_solves(candidate, *args, **kwargs):
        found = original(candidate, *args, **kwargs)
        return found[:3] + (_solution(found[3].cost, success=True),)

    monkeypatch.setattr(table_points, "search", strike_release_solves)
    row, _ = solve_point(TableConfig("kneed", "radau5", 54, THESIS), POINT, None)
    assert [c[0] for c in stand_ins] == ["strike-release"]
    assert row["knee_sequence"] == "strike-release"
    assert row["evidence"].endswith("bent-contact not tried: an earlier sequence was solved")


def test_a_spent_budget_leaves_later_sequences_untried(stand_ins, monkeypatch):
    clock = iter([0.0, 0.0, 500.0])  # budget set, first candidate at once, second after 500 s
    monkeypatch.setattr(table_points, "time", types.SimpleNamespace(perf_counter=lambda: next(clock)))
    row, payload = solve_point(TableConfig("kneed", "radau5", 54, THESIS, max_point_s=300.0), POINT, None)
    assert [c[0] for c in stand_ins] == ["strike-release"]
    assert row["status"] == "failed" and payload is None
    assert "bent-contact not tried: the point's 300 s budget was spent" in row["evidence"]


def test_an_untried_sequence_passes_the_neighbours_iterate_on(stand_ins, monkeypatch):
    """strike-release solved here: bent-contact is not tried, and the payload carries the
    neighbour's bent-contact iterate with the point it solved; it is not this point's own
    optimum (``unpack_payload`` leaves it out), and a later point starts from it."""
    original = table_points.search

    def strike_release_solves(candidate, *args, **kwargs):
        found = original(candidate, *args, **kwargs)
        return found[:3] + (_solution(found[3].cost, success=candidate.knee_sequence == "strike-release"),)

    monkeypatch.setattr(table_points, "search", strike_release_solves)
    far = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}
    neighbour = table_points.pack_payload(NEIGHBOUR, [_solution(0.05), None], [None, (far, np.full(3, 7.0))])
    config = TableConfig("kneed", "radau5", 54, THESIS)
    row, payload = solve_point(config, POINT, neighbour)
    assert row["knee_sequence"] == "strike-release"
    point, found = table_points.unpack_payload_sources(payload)
    assert found[0][0] == POINT and found[1][0] == far and np.all(found[1][1] == 7.0)
    assert table_points.unpack_payload(payload)[1][1] is None      # not this point's optimum
    assert table_points.unpack_payload(payload)[1][0] is not None
    # a point where strike-release fails continues bent-contact from the carried iterate
    stand_ins.clear()
    monkeypatch.setattr(table_points, "search", original)
    row, _ = solve_point(config, {**POINT, "speed_kmh": 5.5}, payload)
    assert [c[0] for c in stand_ins] == ["strike-release", "bent-contact"]
    assert np.all(stand_ins[1][1] == 7.0) and not stand_ins[1][2]
    assert "bent-contact warm from (5 km/h, 0.7 m, 0 deg): solved" in row["evidence"]


def test_resequenced_guess_fits_the_other_sequence_and_holds_its_locked_knees():
    from ocp.hybrid import step_layout
    from problems.gaits.walkers import resequenced_guess

    source_request = GaitRequest(model="kneed", speed_kmh=5.0, step_length=0.7, knee_sequence="strike-release", nodes=30)
    model = source_request.build_model()
    source = step_problem(source_request, model, 30)
    values = {"P": [[1.0] * len(model.control_names)],
              **source_request.walker.state_guess(model, source, "strike-release", 0.7, 0.5)}
    target_request = dataclasses.replace(source_request, knee_sequence="bent-contact")
    target = step_problem(target_request, model, 30)
    guess = resequenced_guess(source, values, target, "bent-contact")
    w = step_layout(target).pack(guess)          # shapes fit the target's layout
    assert w.size == step_layout(target).size
    assert sum(float(np.squeeze(guess[f"T{i}"])) for i in range(3)) == pytest.approx(0.5)
    locked = guess["X1"]                          # bent-contact phase 2: stance knee held
    np.testing.assert_array_equal(locked[:, 1], locked[:, 2])
    np.testing.assert_array_equal(locked[:, 6], locked[:, 7])
    assert np.all(guess["W1"][:, 0] > 0) and np.all(guess["W0"] == 0)


def test_thesis_tries_bent_contact_after_a_converged_but_failed_strike_release(stand_ins, monkeypatch):
    """strike-release converges but the judge fails it (a grazing knee): bent-contact is
    still tried, with the continuation path from the neighbour."""
    original_search, original_judge = table_points.search, table_points.judge
    monkeypatch.setattr(table_points, "search", lambda candidate, *a, **k: original_search(candidate, *a, **k)[:3] + (
        _solution(0.1 if candidate.knee_sequence == "strike-release" else 0.3),))
    monkeypatch.setattr(table_points, "judge", lambda request, model, problem, solution: _Verdict(
        request, "failed" if request.knee_sequence == "strike-release" else "solved",
        "transcription re-simulates with error 1e-3 > 1e-4", solution))
    warm = pack_payload(NEIGHBOUR, [_solution(0.05), _solution(0.2)])
    row, _ = solve_point(TableConfig("kneed", "radau5", 54, THESIS), POINT, warm)
    assert [c[0] for c in stand_ins] == ["strike-release", "bent-contact"]
    assert row["knee_sequence"] == "bent-contact" and row["status"] == "solved"


def test_a_converted_start_is_solved_at_its_source_first(stand_ins):
    """The neighbour holds only a strike-release iterate (on the table's mesh): bent-contact
    starts from it re-cut into bent-contact phases, solved at the neighbour first, then at
    the point."""
    from ocp.hybrid import step_layout
    from problems.gaits.step import initial_guess

    config = TableConfig("kneed", "radau5", 54, THESIS)
    source = dataclasses.replace(table_points.point_request(config, NEIGHBOUR), knee_sequence="strike-release")
    model = source.build_model()
    problem = step_problem(source, model, source.intervals)
    w = step_layout(problem).pack(initial_guess(source, model, problem))
    neighbour = pack_payload(NEIGHBOUR, [dataclasses.replace(_solution(0.05), w=w)])
    row, _ = solve_point(config, POINT, neighbour)
    assert [(c[0], c[4]) for c in stand_ins] == [("strike-release", 4.3), ("bent-contact", 2.15), ("bent-contact", 4.3)]
    target = step_problem(dataclasses.replace(source, knee_sequence="bent-contact"), model, source.intervals)
    assert stand_ins[1][1].size == step_layout(target).size
    assert "bent-contact warm from the strike-release iterate, converted, of (5 km/h, 0.7 m, 2.15 deg) " \
           "(there: IPOPT Solve_Succeeded): solved" in row["evidence"]


def test_the_neighbours_multipliers_go_with_its_own_optimum_only(stand_ins):
    """The winner's lam_g/lam_x in the neighbour's payload warm-start the same sequence
    (bench.gaits_warm: about half the iterations) and are said so in the evidence; the
    cold bent-contact candidate gets none."""
    config = TableConfig("kneed", "radau5", 54, THESIS, max_point_s=120.0)
    winner = Solution(True, "Solve_Succeeded", 0.05, 10, 0.1, 0.0, {}, np.full(3, 0.05), np.array([1.0, -2.0]),
                      np.array([0.5, 0.0, -0.5]))
    row, _ = solve_point(config, POINT, pack_payload(NEIGHBOUR, [winner], winner=0))
    (lam_g, lam_x), none = stand_ins[0][5], stand_ins[1][5]
    assert lam_g.tolist() == [1.0, -2.0] and lam_x.tolist() == [0.5, 0.0, -0.5] and none is None
    assert row["evidence"].startswith("strike-release warm from (5 km/h, 0.7 m, 2.15 deg) with its multipliers: failed")
