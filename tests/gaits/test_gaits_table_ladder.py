"""Issue 16 item 2: the ladder retry stage (``problems.gaits.table_ladder``): rungs, the
order and sources it picks, the committed optima it starts from, and one real Kneed Walker
ladder through the stage's own solve with the table's gates."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ocp.grid import Grid
from ocp.hybrid import step_layout
from ocp.sweep_store import load_payload, payload_name
from problems.gaits.judge import RESIM_TOL, TARGET_RTOL
from problems.gaits.step import step_problem
from problems.gaits.table_ladder import RUNGS, converted, dict_request, rungs, solve_ladder, source_optimum
from problems.gaits.table_ladder_pick import LadderRetry, ladder_distance
from problems.gaits.table_points import TableConfig, unpack_payload_sources

REPOSITORY = Path(__file__).resolve().parents[2]
KW = REPOSITORY / "results/gaits/kneed"
CONFIG = TableConfig("kneed", "radau5", 54, "thesis")
LEVEL = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}


def test_rungs_are_at_most_a_rung_apart_and_end_exactly_on_the_goal():
    start = {"speed_kmh": 4.0, "step_length_m": 0.5, "slope_deg": 2.15}
    goal = {"speed_kmh": 5.0, "step_length_m": 0.6, "slope_deg": 4.3}
    steps = rungs(start, goal)
    assert len(steps) == 4 and steps[-1] == goal          # 2.15 deg / 0.54 -> 4 rungs
    for a, b in zip([start] + steps, steps):
        assert all(abs(b[k] - a[k]) <= RUNGS[k] + 1e-12 for k in RUNGS)
    assert rungs(start, {**start, "speed_kmh": 4.25}) == [{**start, "speed_kmh": 4.25}]


def test_the_chooser_takes_the_nearest_source_and_another_one_next_time():
    grid = Grid.of(speed_kmh=[3.0, 3.5, 4.0], step_length_m=[0.5, 0.6], slope_deg=[0.0, 2.15])
    assert ladder_distance((0, 0, 0), (0, 0, 1)) == 1.5 and ladder_distance((0, 0, 0), (2, 1, 0)) == 3.0
    rows = {idx: {"status": "solved"} for idx in grid.indices()}
    rows[(0, 0, 1)] = rows[(2, 1, 1)] = {"status": "failed"}
    chooser = LadderRetry(grid, rows, attempts=2, max_distance=2.0)
    solved = {idx for idx, row in rows.items() if row["status"] == "solved"}
    first = chooser(grid, solved, {}, set(), (1, 0, 0), 1800.0)
    # both failed points have a source 1 step away; the one nearer the seed goes first
    assert first.retry and first.index == (0, 0, 1) and ladder_distance(first.index, first.source) == 1.0
    second = chooser(grid, solved, {}, {first.index}, (1, 0, 0), 1800.0)
    assert second.index == (2, 1, 1) and "attempt 1 of 2" in second.note
    again = chooser(grid, solved, {}, {second.index}, (1, 0, 0), 1800.0)
    assert again.index == (0, 0, 1) and again.source != first.source and "attempt 2 of 2" in again.note
    assert chooser(grid, solved, {}, {second.index}, (1, 0, 0), 1800.0) is None     # (0,0,1): 2 attempts used
    far = LadderRetry(grid, {(0, 0, 0): {"status": "failed"}}, max_distance=1.0)
    assert far(grid, {(2, 1, 1)}, {}, set(), (1, 0, 0), 1800.0) is None          # 4.5 weighted steps away
    # a resumed stage reads the ladders an earlier run gave a row from its evidence
    rows[(0, 0, 1)] = {"status": "failed", "evidence": f"x || {first.note} || earlier attempt: y"}
    resumed = LadderRetry(grid, rows, attempts=2, max_distance=2.0)
    assert resumed.tried[(0, 0, 1)] == {first.source} and resumed.tried[(2, 1, 1)] == set()
    # --new 1: one more ladder for each row whatever it had before, from a source not in its evidence
    breadth = LadderRetry(grid, rows, max_distance=2.0, new=1)
    pick = breadth(grid, solved, {}, {(2, 1, 1)}, (1, 0, 0), 1800.0)
    assert pick.index == (0, 0, 1) and pick.source != first.source and "attempt 2 of 2" in pick.note
    assert breadth(grid, solved, {}, {(2, 1, 1)}, (1, 0, 0), 1800.0) is None
    breadth.forget(pick)                 # lost with the workers (run_table): the same ladder once more
    assert breadth(grid, solved, {}, {(2, 1, 1)}, (1, 0, 0), 1800.0).source == pick.source
    # order='direction': a speed neighbour (1 step) before a slope one (1.5), a diagonal (2) before a slope one
    only = {(0, 0, 1): {"status": "failed"}}
    by = LadderRetry(grid, only, attempts=3, max_distance=3.0, order="direction")
    picks = []
    for sources in ({(0, 0, 0), (1, 1, 1)}, {(0, 0, 0), (1, 1, 1)}):
        picks.append(by(grid, sources, {}, set(), (1, 0, 0), 1800.0).source)
    assert picks == [(1, 1, 1), (0, 0, 0)]
    assert LadderRetry(grid, only, max_distance=3.0)(grid, {(0, 0, 0), (1, 1, 1)}, {}, set(), (1, 0, 0),
                                                     1800.0).source == (0, 0, 0)


def test_the_source_is_the_stored_winner_with_its_multipliers():
    point = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}
    payload = load_payload(KW / "table.warm" / payload_name(point))
    source, sequence, w, duals = source_optimum(CONFIG, payload)
    assert source == point and sequence == "strike-release"
    request = dict_request(CONFIG, point, sequence)
    assert w.size == step_layout(step_problem(request, request.build_model(), 54)).size
    assert duals is not None and duals[1].shape == w.shape
    # re-cut into bent-contact's phases for the ladder's second sequence
    guess = converted(CONFIG, point, sequence, w, "bent-contact")
    other = dict_request(CONFIG, point, "bent-contact")
    assert guess.shape == (step_layout(step_problem(other, other.build_model(), 54)).size,)
    assert np.all(np.isfinite(guess))


@pytest.fixture(scope="module")
def one_rung():
    """One 0.25-km/h rung from the committed level 5 km/h 0.7 m optimum to 5.25 km/h."""
    payload = load_payload(KW / "table.warm" / payload_name(LEVEL))
    goal = {**LEVEL, "speed_kmh": 5.25}
    return goal, solve_ladder(CONFIG, "test", 1800.0, goal, payload)


@pytest.mark.slow
def test_one_real_ladder_passes_the_table_gates(one_rung):
    goal, (row, payload) = one_rung
    assert row["status"] == "solved", row["reason"]
    assert row["transcription_error"] <= RESIM_TOL and row["resim_error"] <= RESIM_TOL
    assert abs(row["speed_resim_kmh"] - 5.25) <= TARGET_RTOL * 5.25
    assert abs(row["step_resim_m"] - 0.7) <= TARGET_RTOL * 0.7
    assert row["point_method"].startswith("ladder from (5 km/h, 0.7 m, 0 deg) at gait code test")
    assert row["evidence"].startswith("strike-release ladder from (5 km/h, 0.7 m, 0 deg) in 1 rungs: (5.25 km/h")
    assert "not refined, judged on 54 intervals: solved" in row["evidence"]
    # the payload is a source for the next ladder: this point's own optimum, its multipliers
    point, found = unpack_payload_sources(payload)
    assert point == goal and found[0] is not None and found[1] is None
    again = source_optimum(CONFIG, payload)
    assert again[1] == "strike-release" and np.array_equal(again[2], found[0][1]) and again[3] is not None
    assert math.isfinite(row["cost"]) and row["cost"] > 0


def test_a_rung_that_fails_is_halved_then_the_ladder_ends(monkeypatch):
    """Stand-in solver: a rung converges only if it moves the speed by at most 0.1 km/h
    from the last converged one. From 5 to 5.25 km/h the ladder halves its failed rung
    (5.125), and that one (5.0625), climbs 5.0625 -> 5.125, and ends when 5.25 fails a
    third time (2 halvings per ladder)."""
    from types import SimpleNamespace

    from problems.gaits import table_ladder

    class Solver:
        last = 5.0

        def solve(self, w, parameters, cap, duals, max_restorations=None):
            speed = parameters[0] * 3.6
            ok = abs(speed - Solver.last) <= 0.1 + 1e-9
            Solver.last = speed if ok else Solver.last
            return SimpleNamespace(success=ok, status="Solve_Succeeded" if ok else "Stand_In", iterations=3,
                                   w=w, lam_g=np.zeros(0), lam_x=np.zeros(0))

    monkeypatch.setattr(table_ladder, "cached_solver", lambda request, intervals, options: (None, Solver()))
    solution, lines, at, _ = table_ladder.climb(CONFIG, LEVEL, "strike-release", np.zeros(3), None,
                                                {**LEVEL, "speed_kmh": 5.25})
    assert at == {**LEVEL, "speed_kmh": 5.125}                                  # the farthest rung reached
    speeds = [float(line.split(" km/h")[0][1:]) for line in lines]
    assert speeds == [5.25, 5.125, 5.0625, 5.125, 5.25] and solution is None
    assert "IPOPT Solve_Succeeded, 3 iterations, " in lines[2] and "IPOPT Stand_In, 3 iterations, " in lines[-1]


def test_a_failed_rung_at_the_start_itself_is_not_solved_again(monkeypatch):
    """A ladder from its own goal (a converted bent-contact optimum at the point: one rung)
    whose solve fails ends after that one solve: the 'halved' rung would be the same NLP
    from the same iterate (on the committed table 19 such repeats each ended as the solve
    they repeated, ``bench.gaits_failures_rules``); from elsewhere a failed rung is halved."""
    from types import SimpleNamespace

    from problems.gaits import table_ladder
    calls = []

    class Solver:
        def solve(self, w, parameters, cap, duals, max_restorations=None):
            calls.append(parameters[0] * 3.6)
            return SimpleNamespace(success=False, status="Stand_In", iterations=120, w=w, lam_g=np.zeros(0),
                                   lam_x=np.zeros(0))

    monkeypatch.setattr(table_ladder, "cached_solver", lambda request, intervals, options: (None, Solver()))
    solution, lines, at, _ = table_ladder.climb(CONFIG, LEVEL, "bent-contact", np.zeros(3), None, dict(LEVEL))
    assert solution is None and at == LEVEL and len(lines) == 1 and calls == [5.0]
    calls.clear()
    table_ladder.climb(CONFIG, LEVEL, "strike-release", np.zeros(3), None, {**LEVEL, "speed_kmh": 5.25})
    assert [round(c, 9) for c in calls] == [5.25, 5.125, 5.0625]


def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    from problems.gaits.table_ladder import main

    for argv in ([str(tmp_path)], [str(tmp_path), "--attempts", "0"], [str(tmp_path), "--model", "anthropomorphic"]):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1
    (tmp_path / "table.csv").write_text("speed_kmh\n")
    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path), "--workers", "0"])
    assert stop.value.code == 2 and (tmp_path / "table.csv").read_text() == "speed_kmh\n"
    with pytest.raises(SystemExit) as stop:                 # on the committed table, before anything is read
        main([str(KW), "--refine-below", "1e-5", "--summary"])
    assert stop.value.code == 2 and "--refine-below must be > 0.0001" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table.csv"]


def test_touched_optima_are_no_source():
    grid = Grid.of(speed_kmh=[3.0, 3.5], step_length_m=[0.5], slope_deg=[0.0])
    rows = {(0, 0, 0): {"status": "failed"},
            (1, 0, 0): {"status": "solved", "candidates": "strike-release:failed:0.1 bent-contact+touch:solved:0.2"}}
    assert LadderRetry(grid, rows)(grid, {(1, 0, 0)}, {}, set(), (1, 0, 0), 1800.0) is None


def test_counts_reads_slopes_and_the_stage_rows():
    from problems.gaits.table_ladder import counts

    rows = [{"slope_deg": "0.0", "status": "solved", "point_method": "", "seconds": "9"},
            {"slope_deg": "0.0", "status": "solved", "point_method": "ladder from (5 km/h, 0.7 m, 0 deg) at gait code x",
             "seconds": "30", "evidence": "e || ladder retry stage from (5, 0.7, 0), 1 weighted grid steps"},
            {"slope_deg": "4.3", "status": "failed", "point_method": "ladder from (5 km/h, 0.7 m, 0 deg) at gait code x",
             "seconds": "100", "evidence": "ladder retry stage from (5, 0.7, 0) || ladder retry stage from (4, 0.7, 0)"},
            {"slope_deg": "4.3", "status": "failed", "point_method": "search+touch at gait code y", "seconds": "5"}]
    assert counts(rows).splitlines() == ["2 of 4 solved (50 %); by slope 0/4.3: 2/0",
                                         "ladder stage rows solved: 1, median 30.0 s, sum 30 s",
                                         "ladder stage rows failed: 1, median 100.0 s, sum 100 s",
                                         "ladders run on these rows (attempts): 3"]
