"""The touch retry stage of a gait table (``problems.gaits.table_touch``, issue 16 items 1-2):
which failed rows it retries, from where, how the table records it, bad input; and the
point search's touch step only acting on a converged gait whose transcription fails."""

from __future__ import annotations

import csv
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from ocp.grid import Grid
from ocp.sweep_store import SweepStore
from problems.gaits import table_points
from problems.gaits.table_touch import (POINT_METHOD, TouchRetry, main, stored_settings, touch_candidates,
                                        with_method_column)
from problems.gaits.table import axis_values
from problems.gaits.table_points import table_fields
from problems.gaits.table_schedule import drop_row
from problems.gaits.walkers import walker_task

TABLE = Path(__file__).resolve().parents[2] / "results/gaits/kneed/table.csv"
GRAZE = ("strike-release warm from (4.5 km/h, 0.8 m, -4.3 deg): failed (NLP not solved (Infeasible_Problem_Detected); "
         "transcription re-simulates with error 1.48e-03 > 1e-04), cost 0.1142, 25 iterations, IPOPT "
         "Infeasible_Problem_Detected | bent-contact warm from (4.5 km/h, 0.8 m, -4.3 deg): failed (transcription "
         "re-simulates with error 1.32e-03 > 1e-04), cost 0.02839, 26 iterations, IPOPT Solve_Succeeded || budget 120 s")


def test_touch_candidates_are_converged_transcription_failures_below_the_cap():
    assert touch_candidates({"status": "failed", "evidence": GRAZE}) == [("bent-contact", 1.32e-3)]  # not the unconverged one
    assert touch_candidates({"status": "failed", "evidence": GRAZE}, max_error=1e-3) == []
    assert touch_candidates({"status": "solved", "evidence": GRAZE}) == []
    earlier = f"strike-release warm from (1 km/h, 0 m, 0 deg): failed (x) || note || earlier attempt: {GRAZE}"
    assert touch_candidates({"status": "failed", "evidence": earlier}) == []   # only the latest attempt counts
    tried = GRAZE.replace("(4.5 km/h, 0.8 m, -4.3 deg): failed (trans", "(4.5 km/h, 0.8 m, -4.3 deg) (touch retry: "
                                                                       "no graze of a free knee limit): failed (trans")
    assert touch_candidates({"status": "failed", "evidence": tried}) == []     # retried once only
    # a ladder row's second sequence (session 11's form, and the current one)
    for ladder in ("strike-release ladder from (3.5 km/h, 0.7 m, -2.15 deg) in 2 rungs: x: stopped after 6 solves | then "
                   "bent-contact, converted from it at (3.5625 km/h, 0.8 m, -2.15 deg): bent-contact ladder from (3.5625 km/h, "
                   "0.8 m, -2.15 deg) in 1 rungs: y; judged on 54 intervals: failed (transcription re-simulates with error "
                   "2.97e-02 > 1e-04), cost 0.1, IPOPT Solve_Succeeded",
                   "strike-release ladder from (3.5 km/h, 0.7 m, -2.15 deg) in 2 rungs: x: stopped after 6 solves; then "
                   "bent-contact from (3.5625 km/h, 0.8 m, -2.15 deg), converted | bent-contact ladder from (3.5625 km/h, "
                   "0.8 m, -2.15 deg) in 1 rungs: y; judged on 54 intervals: failed (transcription re-simulates with error "
                   "2.97e-02 > 1e-04), cost 0.1, IPOPT Solve_Succeeded"):
        assert touch_candidates({"status": "failed", "evidence": ladder}) == [("bent-contact", 2.97e-2)]


def test_the_committed_kw_table_went_through_the_stage():
    """Session 10 ran the stage on the committed KW table: no row is left that it would
    retry (each eligible row was retried once: its latest attempt is the stage's) but rows
    the later ladder stage (sessions 11-13) rewrote, every row it wrote names its method
    (rows the ladder stage rewrote keep the touch attempt in their evidence), and
    bench.gaits_exact's graze 4/0.9/-4.3 is solved by it."""
    with open(TABLE, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert not [r for r in rows if touch_candidates(r) and not r["point_method"].startswith("ladder ")]
    staged = {(r["speed_kmh"], r["step_length_m"], r["slope_deg"]): r for r in rows
              if r["point_method"].startswith("search+touch")}
    assert all("touch retry stage from" in r["evidence"] for r in staged.values())
    assert sum("touch retry stage from" in r["evidence"] for r in rows) >= 9
    graze = staged[("4.0", "0.9", "-4.3")]
    assert graze["status"] == "solved" and "bent-contact+touch:solved" in graze["candidates"]
    assert float(graze["transcription_error"]) <= 1e-4 < 1.55e-2     # 1.55e-2 without the touch


def test_touch_retry_starts_from_the_rows_own_source_if_solved_before_the_stage():
    grid = Grid.of(a=[0.0, 1.0, 2.0], b=[0.0, 1.0])
    rows = {(1, 0): {"status": "failed", "evidence": GRAZE, "warm_from": "2;0"},
            (1, 1): {"status": "failed", "evidence": GRAZE, "warm_from": "2;1"},
            (0, 0): {"status": "solved", "evidence": "", "warm_from": ""},
            (2, 0): {"status": "solved", "evidence": "", "warm_from": ""}}
    chooser = TouchRetry(rows, frozenset({(0, 0), (2, 0)}))
    assert chooser.pending == {(1, 0), (1, 1)}
    picks = [chooser(grid, {(0, 0), (2, 0)}, {}, set(), (0, 0), 600.0) for _ in range(3)]
    assert [(p.index, p.source, p.retry, p.budget_s) for p in picks[:1]] == [((1, 0), (2, 0), True, 120.0)]
    # (1, 1)'s own start (2, 1) was not solved, nor a neighbour: the nearest solved point (2 steps)
    assert picks[1].index == (1, 1) and picks[1].source in {(0, 0), (2, 0)}
    assert picks[2] is None and "touch retry stage" in picks[0].note


def test_method_column_is_added_once_and_settings_kept(tmp_path):
    path = tmp_path / "table.csv"
    with open(TABLE, newline="") as fh:            # the committed table as it was before the stage
        header, *body = list(csv.reader(fh))
    keep = [k for k, name in enumerate(header) if name != POINT_METHOD]
    with open(path, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows([[row[k] for k in keep] for row in [header, *body]])
    fields = table_fields(walker_task("kneed"))
    before = stored_settings(path, fields, ("speed_kmh", "step_length_m", "slope_deg"))
    with_method_column(path, fields)
    with_method_column(path, fields)
    with open(path, newline="") as fh:
        header, *body = list(csv.reader(fh))
    assert header.count(POINT_METHOD) == 1 and header.index(POINT_METHOD) == header.index(fields[-1]) + 1
    assert all(r[header.index(POINT_METHOD)] == "" for r in body)
    assert stored_settings(path, fields, ("speed_kmh", "step_length_m", "slope_deg")) == before
    assert before["method"] == "radau5" and "warm_from" not in before and "evidence" not in before
    # the store the stage opens reads every row under the table's own settings; a retried row replaces its old one
    grid = Grid(tuple((n, axis_values(a)) for n, a in walker_task("kneed").table_axes.items()))
    store = SweepStore(path, grid, fields + (POINT_METHOD,), settings=before)
    idx = grid.index({"speed_kmh": 4.5, "step_length_m": 0.8, "slope_deg": -4.3})
    count = len(store.done())
    store = drop_row(store, idx)
    store.append(idx, {"status": "failed", POINT_METHOD: "search+touch at gait code x"}, None)
    again = SweepStore(path, grid, fields + (POINT_METHOD,), settings=before)
    assert len(again.done()) == count and again.rows()[idx][POINT_METHOD] == "search+touch at gait code x"


@pytest.mark.parametrize("argv", [["/no/such/dir"], ["DIR", "--model", "anthropomorphic"],
                                  ["DIR", "--max-transcription-error", "1e-5"], ["DIR", "--workers", "0"]])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, argv, capsys):
    (tmp_path / "table.csv").write_text("speed_kmh\n")
    argv = [str(tmp_path) if a == "DIR" else a for a in argv]
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2 and len(capsys.readouterr().err.strip().splitlines()) == 1
    assert (tmp_path / "table.csv").read_text() == "speed_kmh\n"


def _gait(status: str, success: bool, error: float):
    return SimpleNamespace(status=status, solution=SimpleNamespace(success=success), transcription_error=error)


def test_touch_step_only_for_a_converged_gait_failing_its_transcription(monkeypatch):
    calls = []
    monkeypatch.setattr(table_points, "touch_retry", lambda *a, **k: calls.append(a) or None)
    later = time.perf_counter() + 100.0
    for gait in (_gait("solved", True, 1e-9), _gait("failed", False, 1e-3), _gait("failed", True, 5e-5)):
        assert table_points._touched((), gait, later, 300) == (gait, "")
    assert not calls
    gait = _gait("failed", True, 1.3e-3)
    assert table_points._touched(("r", "m", "p", "s"), gait, later, 300) == (gait, "touch retry: no graze of a free knee limit")
    assert len(calls) == 1
    assert table_points._touched((), gait, time.perf_counter(), 300) == (gait, "touch retry: no time left")


def test_the_stage_retries_the_converged_sequence_alone(monkeypatch):
    """``TableConfig.only``: the other candidates are not tried and the retried one gets the
    point's whole budget (the stage at load 10 ran strike-release out of its half first)."""
    import numpy as np

    from ocp.solve import Solution
    from problems.gaits.table_points import TableConfig, pack_payload, search_point

    rows = {(1, 0): {"status": "failed", "evidence": GRAZE, "warm_from": ""}}
    assert TouchRetry(rows, frozenset()).sequences == {(1, 0): "bent-contact"}
    caps = []

    def search(candidate, w, warm_request, options, cold_fallback, refinements, warm_duals=None):
        caps.append((candidate.knee_sequence, options.extra["max_wall_time"]))
        return candidate, None, None, Solution(False, "Maximum_WallTime_Exceeded", 0.1, 1, 0.1, 0.0, {},
                                               np.zeros(3), np.zeros(0), np.zeros(0))

    verdict = lambda request, model, problem, solution: SimpleNamespace(  # noqa: E731
        request=request, status="failed", reason="x", solution=solution, transcription_error=1.0)
    monkeypatch.setattr(table_points, "search", search)
    monkeypatch.setattr(table_points, "judge", verdict)
    monkeypatch.setattr(table_points, "Gait", SimpleNamespace)
    monkeypatch.setattr(table_points, "best_gait", lambda gaits: gaits[0])
    monkeypatch.setattr(table_points, "_converted_start", lambda *a: None)
    point = {"speed_kmh": 4.5, "step_length_m": 0.8, "slope_deg": -4.3}
    config = TableConfig("kneed", "radau5", 54, "thesis", max_point_s=120.0, touch=True, only="bent-contact")
    _, results, starts, _ = search_point(config, point, pack_payload(point, [None, None]))
    assert starts[0] == "not tried: this search retries bent-contact only" and results[0] is None
    assert [c[0] for c in caps] == ["bent-contact"] and caps[0][1] > 60.0     # (without only: half of 120 s)
