"""Issue 16 item 2 (every unsolved point carries evidence): a table point's worker notes
each candidate knee sequence's start and outcome in a journal, and a point the scheduler
ends at its hard limit gets that journal in its evidence instead of nothing. The point's
searches are stand-ins (no IPOPT); the scheduler test runs the real worker process."""

from __future__ import annotations

import csv
import dataclasses
import functools
import re
import time
import types

import numpy as np

from ocp.grid import Grid
from ocp.solve import Solution
from ocp.sweep_store import SweepStore
from problems.gaits import table_points
from problems.gaits.table_journal import journal_text, journal_writer
from problems.gaits.table_points import TableConfig, pack_payload, solve_point
from problems.gaits.table_schedule import run_table
from problems.gaits.walkers import THESIS

POINT = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 4.3}
NEIGHBOUR = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 2.15}


def _solution(cost: float, success: bool) -> Solution:
    return Solution(success, "Solve_Succeeded" if success else "Maximum_WallTime_Exceeded", cost, 10, 0.1, 0.0,
                    {}, np.full(3, cost), np.zeros(0), np.zeros(0))


@dataclasses.dataclass
class _Verdict:
    request: object
    status: str
    reason: str
    solution: Solution


def _stand_in_judging(monkeypatch) -> None:
    """Judge, pick and tabulate stand-in solutions without a walker: solved iff the NLP succeeded."""
    monkeypatch.setattr(table_points, "judge", lambda request, model, problem, solution: _Verdict(
        request, "solved" if solution.success else "failed", "" if solution.success else "NLP not solved", solution))
    monkeypatch.setattr(table_points, "Gait", _Verdict)
    monkeypatch.setattr(table_points, "best_gait", lambda gaits: next(g for g in gaits if g.status == "solved"))
    monkeypatch.setattr(table_points, "gait_row", lambda gait, model: {"status": gait.status})


def test_the_journal_notes_each_candidates_start_and_outcome(monkeypatch, tmp_path):
    def search(candidate, w, warm_request, options, cold_fallback, refinements, warm_duals=None):
        return candidate, None, None, _solution(0.2, success=candidate.knee_sequence == "bent-contact")

    monkeypatch.setattr(table_points, "build_nlps", lambda config, point: None)   # (stand-in searches)
    monkeypatch.setattr(table_points, "search", search)
    _stand_in_judging(monkeypatch)
    journal = tmp_path / "point.txt"
    warm = pack_payload(NEIGHBOUR, [_solution(0.05, True)])
    row, _ = solve_point(TableConfig("kneed", "radau5", 54, THESIS, max_point_s=120.0), POINT, warm, str(journal))
    lines = journal.read_text().splitlines()
    # (half of the 120-s budget; 59 s when the machine is loaded enough that a second passed)
    assert re.fullmatch(r"strike-release warm from \(5 km/h, 0.7 m, 2.15 deg\): started, wall cap (59|60) s", lines[0])
    assert lines[1].startswith("strike-release warm from (5 km/h, 0.7 m, 2.15 deg): failed (NLP not solved)")
    assert lines[2].startswith("bent-contact cold: started") and lines[3].startswith("bent-contact cold: solved")
    assert len(lines) == 4
    # the journal's outcome lines are the row's evidence, candidate by candidate
    assert row["evidence"] == " | ".join(lines[1::2])
    assert journal_text(journal) == " | ".join(lines) and journal_text(tmp_path / "none.txt") == ""


def _noting_then_hanging(budget_s: float, point: dict, warm, progress=None):
    note = journal_writer(progress)
    note("strike-release cold: started, wall cap 60 s")
    note("strike-release cold: failed (NLP not solved (Maximum_WallTime_Exceeded)), cost 0.1, 9 iterations")
    note("bent-contact cold: started, wall cap 60 s")
    time.sleep(120)


def test_a_point_ended_at_its_hard_limit_keeps_its_journal_as_evidence(tmp_path):
    grid = Grid.of(a=[0.0])
    store = SweepStore(tmp_path / "t.csv", grid, ("status", "reason", "evidence"))
    start = time.perf_counter()
    # the hard limit (1.5 x 1 s + 2 s) counts from the worker's start of the point (its
    # imports under load do not count), and the worker notes at once
    summary = run_table(grid, functools.partial(_noting_then_hanging), store, (0,), 1.0, workers=1,
                        hard_extra_s=2.0, first_pass_s=1.0, journal=True)
    assert time.perf_counter() - start < 30 and (summary.solved, summary.failed) == (0, 1)
    with open(tmp_path / "t.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["status"] == "failed" and "over the hard limit 4 s" in row["evidence"]
    assert ("(before it was ended: strike-release cold: started, wall cap 60 s | strike-release cold: failed "
            "(NLP not solved (Maximum_WallTime_Exceeded)), cost 0.1, 9 iterations | bent-contact cold: started, "
            "wall cap 60 s)") in row["evidence"]


def _noting_then_dividing_by_zero(budget_s: float, point: dict, warm, progress=None):
    note = journal_writer(progress)
    note("strike-release warm from (5 km/h, 0.6 m, 2.15 deg): started, wall cap 60 s")
    return 0.1 / 0.0


def test_a_crashed_search_keeps_where_it_crashed_and_its_journal(tmp_path):
    """A search that raises (the KW table's 5/0.6/+4.3 ZeroDivisionError of session 9) is a
    failed row with the exception, where it was raised and the journal up to it; a store
    without a reason column keeps the rest (the scheduler drops the keys it has no column for)."""
    from problems.gaits.table_journal import crash_row

    journal = tmp_path / "p.txt"
    try:
        _noting_then_dividing_by_zero(1.0, POINT, None, str(journal))
    except ZeroDivisionError as exc:
        row = crash_row(exc, journal)
    assert row["status"] == "error: ZeroDivisionError: float division by zero"
    assert row["reason"].startswith("search crashed at test_gaits_table_journal.py:")
    assert row["evidence"].endswith("(before it: strike-release warm from (5 km/h, 0.6 m, 2.15 deg): started, "
                                    "wall cap 60 s)")
    grid = Grid.of(a=[0.0])
    store = SweepStore(tmp_path / "t.csv", grid, ("status", "evidence"))
    summary = run_table(grid, functools.partial(_noting_then_dividing_by_zero), store, (0,), 5.0, workers=1,
                        journal=True)
    assert (summary.solved, summary.failed) == (0, 1)
    with open(tmp_path / "t.csv", newline="") as fh:
        (stored,) = list(csv.DictReader(fh))
    assert stored["status"].startswith("error: ZeroDivisionError") and "search crashed at" in stored["evidence"]
    assert "(before it: strike-release warm from" in stored["evidence"]


def test_the_nlps_are_built_before_the_points_budget_starts(monkeypatch, tmp_path):
    """``table_points.build_nlps``: the stand-in builds of both knee sequences (1.5 s each on a
    fake clock, so the machine's load plays no part) happen before the 6-s budget's clock
    starts, so the first candidate's wall cap is exactly half of the whole budget, 3 s (it would
    be half of what the builds left, 1.5 s, if they counted), and the worker's start mark, which
    the scheduler's hard limit counts from, is written after the builds."""
    from problems.gaits import table_journal

    clock = {"t": 1000.0}
    fake_time = types.SimpleNamespace(perf_counter=lambda: clock["t"], time=lambda: clock["t"])
    monkeypatch.setattr(table_points, "time", fake_time)
    monkeypatch.setattr(table_journal, "time", fake_time)
    built, caps = [], []

    def build(request, intervals, options):
        built.append(request.knee_sequence)
        clock["t"] += 1.5

    def search(candidate, w, warm_request, options, cold_fallback, refinements, warm_duals=None):
        caps.append(options.extra["max_wall_time"])
        return candidate, None, None, _solution(0.2, success=candidate.knee_sequence == "bent-contact")

    monkeypatch.setattr(table_points, "cached_solver", build)
    monkeypatch.setattr(table_points, "search", search)
    _stand_in_judging(monkeypatch)
    journal = tmp_path / "point.txt"
    before = clock["t"]
    solve_point(TableConfig("kneed", "radau5", 54, THESIS, max_point_s=6.0), POINT,
                pack_payload(NEIGHBOUR, [_solution(0.05, True)]), str(journal))
    assert built == ["strike-release", "bent-contact"] and len(caps) == 2
    assert caps[0] == 3.0, caps
    # the scheduler's hard limit counts from after the builds too (the start mark is written then)
    assert float((tmp_path / "point.txt.started").read_text()) == before + 3.0
