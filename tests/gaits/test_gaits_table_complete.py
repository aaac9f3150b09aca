"""Issue 16 item 2 (complete tables, evidence on every unsolved row): finishing a table by
scheduler rules only. ``--complete`` solves exactly the points without a row (never a
retry), a point with no solved neighbour warm from the nearest solved point (named in its
evidence and ``warm_from``); ``--evidence-retry`` re-runs once each hard-limit row that
holds no candidate's result. Fake solves on a 4 x 3 grid through the real worker process."""

from __future__ import annotations

import csv
import functools

import numpy as np
import pytest

from ocp.grid import Grid
from ocp.sweep_store import SweepStore
from problems.gaits.table_complete import RERUN_NOTE, EvidenceRetry, choose_complete, nearest_solved, needs_evidence
from problems.gaits.table_schedule import run_table

GRID = Grid.of(a=[0.0, 1.0, 2.0, 3.0], b=[0.0, 1.0, 2.0])


def fake_solve(fails: tuple, budget_s: float, point: dict, warm):
    here = (point["a"], point["b"])
    source = None if warm is None else (float(warm[0]), float(warm[1]))
    ok = here not in fails
    return ({"status": "solved" if ok else "failed", "evidence": f"from {source}"},
            np.array(here, dtype=float) if ok else None)


def _rows(path):
    with open(path, newline="") as fh:
        return {(float(r["a"]), float(r["b"])): r for r in csv.DictReader(fh)}


def test_nearest_solved_counts_grid_steps_and_prefers_the_last_axis():
    assert nearest_solved(GRID, (3, 0), {(1, 1), (0, 0)}) == (0, 0)          # a tie of 3 steps: the smaller index
    assert nearest_solved(GRID, (3, 0), {(0, 0), (3, 2)}) == (3, 2)          # 2 steps beat 3
    assert nearest_solved(GRID, (0, 0), {(0, 2), (2, 0)}) == (0, 2)          # tie of 2: the later axis (b) first
    assert nearest_solved(GRID, (0, 0), set()) is None


def test_choose_complete_never_retries_and_reaches_isolated_points():
    seed = (0, 0)
    solved = {(0, 0), (0, 1), (0, 2)}
    failed = {(1, 0): frozenset(), (1, 1): frozenset(), (1, 2): frozenset()}  # a wall of failures at a = 1
    pick = choose_complete(GRID, solved, failed, set(), seed, 600.0)
    assert pick.index[0] == 2 and not pick.retry and pick.budget_s == 120.0
    assert pick.source in solved and "nearest solved point" in pick.note and "2 grid steps" in pick.note
    everything = {idx: frozenset() for idx in GRID.indices() if idx not in solved}
    assert choose_complete(GRID, solved, everything, set(), seed, 600.0) is None   # every point has a row


def test_complete_run_fills_every_point_and_records_the_start(tmp_path):
    store = SweepStore(tmp_path / "t.csv", GRID, ("status", "evidence"))
    solve = functools.partial(fake_solve, ((1.0, 0.0), (1.0, 1.0), (1.0, 2.0)))
    run_table(GRID, solve, store, (0, 0), 600.0, workers=1)      # plain continuation stops at the wall
    assert len(_rows(tmp_path / "t.csv")) == 6
    store = SweepStore(tmp_path / "t.csv", GRID, ("status", "evidence"))
    summary = run_table(GRID, solve, store, (0, 0), 600.0, workers=1, chooser=choose_complete)
    rows = _rows(tmp_path / "t.csv")
    assert len(rows) == GRID.size and (summary.solved, summary.failed) == (6, 0)   # no failed row re-run
    far = [r for r in rows.values() if "nearest solved point" in r["evidence"]]
    assert len(far) == 1 and far[0]["a"] == "2.0" and far[0]["warm_from"].split(";")[0] == "0"
    assert far[0]["evidence"].startswith("from (0.0, ")                  # the solve got that payload


def test_evidence_retry_reruns_only_hard_limit_and_crash_rows_without_a_result(tmp_path):
    ended = ("stopped after 240 s, over the hard limit 240 s of its 120-s budget (no candidate's result: "
             "the search was ended) || budget 120 s (first pass)")
    journalled = ("stopped after 240 s, over the hard limit 240 s of its 120-s budget (before it was ended: "
                  "strike-release warm from (1 km/h, 0 m, 0 deg): started)")
    assert needs_evidence({"status": "failed", "evidence": ended})
    assert not needs_evidence({"status": "failed", "evidence": journalled})
    assert not needs_evidence({"status": "failed", "evidence": f"x || {RERUN_NOTE} || earlier attempt: {ended}"})
    crashed = "error: ZeroDivisionError: float division by zero"
    assert needs_evidence({"status": crashed, "evidence": "budget cut to 120 s (of 600 s)"})      # session 9's row
    assert not needs_evidence({"status": crashed, "evidence": "search crashed at judge.py:138 (nothing noted before it)"})
    assert not needs_evidence({"status": crashed, "evidence": f"x || {RERUN_NOTE} || earlier attempt: y"})
    grid = Grid.of(a=[0.0, 1.0, 2.0], b=[0.0])
    store = SweepStore(tmp_path / "t.csv", grid, ("status", "evidence"))
    store.append((0, 0), {"status": "solved", "evidence": ""}, np.array([0.0, 0.0]))
    store.append((1, 0), {"status": "failed", "evidence": ended}, None, warm_from=(0, 0))
    store.append((2, 0), {"status": "failed", "evidence": journalled}, None)
    chooser = EvidenceRetry(store.rows())
    summary = run_table(grid, functools.partial(fake_solve, ((1.0, 0.0), (2.0, 0.0))), store, (0, 0), 600.0,
                        workers=1, chooser=chooser)
    rows = _rows(tmp_path / "t.csv")
    assert (summary.solved, summary.failed) == (0, 1) and len(rows) == 3
    again = rows[(1.0, 0.0)]["evidence"]
    assert RERUN_NOTE in again and "earlier attempt: " + ended.split(" ||")[0] in again
    assert rows[(2.0, 0.0)]["evidence"] == journalled                      # untouched
    assert not EvidenceRetry(SweepStore(tmp_path / "t.csv", grid, ("status", "evidence")).rows()).pending


@pytest.mark.parametrize("bad", [["--complete", "--retry-failed"], ["--evidence-retry", "--complete"],
                                 ["--complete", "--warm-table", "x"], ["--report-only", "--complete"]])
def test_contradictory_modes_are_bad_input(tmp_path, bad, capsys):
    from problems.gaits.table import main

    with pytest.raises(SystemExit) as exit_:
        main(["--model", "kneed", "--out", str(tmp_path / "t"), *bad])
    assert exit_.value.code == 2 and capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "t").exists()
