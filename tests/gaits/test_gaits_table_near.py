"""Issue 16 items 1-2: the ladder stage's near-miss refinement (``problems.gaits.
table_near``) solves a converged optimum whose transcription is within 1e-4 once more on
the next mesh and keeps the finer optimum only if the judge passes it; the chooser's
``--again`` ignores the ladders in the rows' evidence (stand-in solver and judge: no NLP)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from problems.gaits import table_near


@dataclasses.dataclass(frozen=True)
class Request:
    """The part of a ``GaitRequest`` the refinement uses (a real one builds its model)."""
    nodes: int

    @property
    def intervals(self) -> int:
        return self.nodes

    def build_model(self):
        return None


def _gait(status="failed", success=True, transcription=8e-5, nodes=81):
    request = Request(nodes)
    solution = SimpleNamespace(success=success, values={"X0": np.zeros((1, 3))})
    return SimpleNamespace(request=request, status=status, solution=solution, transcription_error=transcription,
                           x0=np.array([1.19e-4, 0.0, 0.0]), problem="coarse", reason="exact orbit is 0.000119 from ...")


def test_only_a_converged_near_miss_within_the_table_s_meshes_is_solved_again(monkeypatch):
    solves, verdicts = [], []

    class Solver:
        nlp = SimpleNamespace(layout=SimpleNamespace(pack=lambda guess: guess))

        def solve(self, w, parameters, cap, duals=None, max_restorations=None):
            solves.append(w)
            return SimpleNamespace(success=True, status="Solve_Succeeded", iterations=9)

    monkeypatch.setattr(table_near, "cached_solver", lambda request, intervals, options: ("fine", Solver()))
    monkeypatch.setattr(table_near, "resample_guess", lambda problem, values, finer: (problem, finer))
    monkeypatch.setattr(table_near, "nlp_parameters", lambda request: None)
    monkeypatch.setattr(table_near, "judge", lambda request, model, problem, solution: SimpleNamespace(
        request=request, status=verdicts[0], reason="exact orbit is 2e-4 from the transcription"))
    assert table_near.finest(54) == 122
    for gait in (_gait("solved"), _gait(success=False), _gait(transcription=2e-4), _gait(nodes=122)):
        assert table_near.near_refined(gait, 122) == (gait, "") and not solves
    verdicts[:] = ["solved"]
    gait = _gait()
    found, note = table_near.near_refined(gait, 122)
    assert solves == [("coarse", "fine")] and found.status == "solved" and found.request.intervals == 122
    assert note.startswith("; near miss on 81 intervals (exact orbit 0.000119 from the transcription, transcription "
                           "error 8e-05) solved on 122 intervals: solved")
    verdicts[:] = ["failed"]
    kept, note = table_near.near_refined(gait, 122)
    assert kept is gait and "solved on 122 intervals: failed (exact orbit is 2e-4" in note


def test_again_ignores_the_ladders_in_the_evidence():
    from ocp.grid import Grid
    from problems.gaits.table_ladder_pick import LadderRetry

    grid = Grid.of(speed_kmh=[3.0, 3.5], step_length_m=[0.7], slope_deg=[4.3])
    rows = {(0, 0, 0): {"status": "solved"},
            (1, 0, 0): {"status": "failed", "evidence": "x || ladder retry stage from (3, 0.7, 4.3), 1 weighted grid "
                                                        "steps, attempt 1 of 1 || earlier attempt: y"}}
    assert LadderRetry(grid, rows, 1)(grid, {(0, 0, 0)}, {}, set(), (0, 0, 0), 1800.0) is None
    pick = LadderRetry(grid, rows, 1, again=True)(grid, {(0, 0, 0)}, {}, set(), (0, 0, 0), 1800.0)
    assert (pick.index, pick.source) == ((1, 0, 0), (0, 0, 0))


def test_the_stage_s_deeper_level_reaches_183_intervals_and_no_further(monkeypatch):
    """``--refinements 3``: a near miss on 122 intervals is solved once more on 183 (the
    speed chains' deeper level), with the same judge; the stored-mesh reader goes as deep."""
    monkeypatch.setattr(table_near, "cached_solver", lambda request, intervals, options: ("fine", SimpleNamespace(
        nlp=SimpleNamespace(layout=SimpleNamespace(pack=lambda guess: guess)),
        solve=lambda *a, **k: SimpleNamespace(success=True, status="Solve_Succeeded", iterations=5))))
    monkeypatch.setattr(table_near, "resample_guess", lambda problem, values, finer: None)
    monkeypatch.setattr(table_near, "nlp_parameters", lambda request: None)
    monkeypatch.setattr(table_near, "judge", lambda request, model, problem, solution: SimpleNamespace(
        request=request, status="solved"))
    assert [table_near.finest(54, k) for k in range(4)] == [54, 81, 122, 183]
    assert table_near.STORED_REFINEMENTS == 3
    found, note = table_near.near_refined(_gait(nodes=122), table_near.finest(54, 3))
    assert found.request.intervals == 183 and "solved on 183 intervals: solved" in note
    assert table_near.near_refined(_gait(nodes=183), table_near.finest(54, 3))[1] == ""


def test_refinements_out_of_range_is_bad_input(capsys):
    """On the committed table, before anything is read or written."""
    import pytest
    from problems.gaits import table_ladder

    directory = Path(__file__).resolve().parents[2] / "results/gaits/kneed"
    before = (directory / "table.csv").stat().st_mtime_ns
    for value in ("4", "-1"):
        with pytest.raises(SystemExit) as exc:
            table_ladder.main([str(directory), "--refinements", value, "--summary"])
        assert exc.value.code == 2 and "--refinements must be 0..3" in capsys.readouterr().err
    assert (directory / "table.csv").stat().st_mtime_ns == before


def test_a_ladder_refines_and_retries_its_near_miss_as_deep_as_its_levels(monkeypatch):
    """``table_ladder.attempt(..., levels=k)``: the optimum at the point is refined at most
    ``k`` times and its near miss retried up to ``finest(54, k)`` intervals (stand-ins: no NLP);
    the refinement's solves are in the evidence, read as neither a rung nor the verdict."""
    from bench.gaits_failures_rules import ladders
    from problems.gaits import table_ladder
    from problems.gaits.table_failures_parts import outcome

    RUNG = "(7 km/h, 1 m, 4.3 deg) IPOPT Solve_Succeeded, 11 iterations, 4.7 s"

    calls = []
    request = SimpleNamespace(intervals=54, build_model=lambda: "model")
    solution = SimpleNamespace(cost=1.0, status="Solve_Succeeded")
    gait = SimpleNamespace(status="solved", request=request, solution=solution)
    monkeypatch.setattr(table_ladder, "climb", lambda *a: (solution, [RUNG], {}, np.zeros(1)))
    monkeypatch.setattr(table_ladder, "dict_request", lambda config, point, sequence: request)
    monkeypatch.setattr(table_ladder, "transcription_error", lambda model, solution: 1e-3)
    monkeypatch.setattr(table_ladder, "step_problem", lambda *a: "problem")
    monkeypatch.setattr(table_ladder, "refine", lambda *a, log: calls.append(("refine", a[-1])) or log.append(
        "refinement at (7 km/h, 1 m, 4.3 deg) on 81: IPOPT Maximum_Iterations_Exceeded, 60 iterations, 30.1 s") or a[:4])
    monkeypatch.setattr(table_ladder, "judge", lambda *a: gait)
    monkeypatch.setattr(table_ladder, "near_refined", lambda found, most: calls.append(("near", most)) or (found, ""))
    point = {"speed_kmh": 7.0, "step_length_m": 1.0, "slope_deg": 4.3}
    for levels, finest in ((2, 122), (3, 183)):
        calls.clear()
        _, text, _, _ = table_ladder.attempt(None, point, "strike-release", np.zeros(1), None, point,
                                             lambda text: None, refine_below=math.inf, levels=levels)
        assert calls == [("refine", levels), ("near", finest)]
        assert "refined (81 intervals Maximum_Iterations_Exceeded in 60 iterations, 30.1 s), judged on 54" in text
        assert text.count("IPOPT ") == 2 and text.endswith("IPOPT Solve_Succeeded")    # the rung's, the verdict's
        assert outcome(text) == ("near", 1e-3)
        row = {"speed_kmh": "7", "step_length_m": "1", "slope_deg": "4.3", "evidence": text}
        (ladder,) = ladders([row])
        assert [s.iterations for s in ladder.solves] == [11] and ladder.end == "solved"


def test_a_near_miss_that_stays_one_is_solved_on_each_finer_mesh_in_turn(monkeypatch):
    """From 54 intervals (orbit 4.97e-04 away, as 6 km/h 0.6 m +4.3 deg in session 15) the
    stand-in judge fails 81 and 122 as near misses and passes 183: three solves, each warm
    from the level before; with 122 the finest mesh the 54-interval gait is kept."""
    solves = []
    monkeypatch.setattr(table_near, "cached_solver", lambda request, intervals, options: (intervals, SimpleNamespace(
        nlp=SimpleNamespace(layout=SimpleNamespace(pack=lambda guess: guess)),
        solve=lambda w, *a, **k: solves.append(w) or SimpleNamespace(success=True, status="Solve_Succeeded",
                                                                     iterations=5, values={"X0": np.zeros((1, 3))}))))
    monkeypatch.setattr(table_near, "resample_guess", lambda problem, values, finer: (problem, finer))
    monkeypatch.setattr(table_near, "nlp_parameters", lambda request: None)

    def judge(request, model, problem, solution):
        if request.intervals == 183:
            return SimpleNamespace(request=request, status="solved")
        return SimpleNamespace(**{**vars(_gait(nodes=request.intervals)), "problem": problem, "solution": solution})

    monkeypatch.setattr(table_near, "judge", judge)
    gait = _gait(nodes=54)
    found, note = table_near.near_refined(gait, 183)
    assert solves == [("coarse", 81), (81, 122), (122, 183)] and found.status == "solved"
    assert found.request.intervals == 183 and note.count("; near miss on ") == 3
    assert "solved on 122 intervals: failed (exact orbit" in note and note.endswith("183 intervals: solved, IPOPT "
                                                                                      "Solve_Succeeded")
    solves.clear()
    kept, note = table_near.near_refined(gait, 122)
    assert kept is gait and solves == [("coarse", 81), (81, 122)] and note.count("; near miss on ") == 2
