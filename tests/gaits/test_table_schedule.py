"""Issue 16 item 2/3 (throughput): the table scheduler solves points next to a failure
last and with a cut budget (written into their evidence), retries a failed point only
from a solved neighbour it was not started from, and replaces its row; a fake solve on a
3 x 3 grid, run through the real worker process."""

from __future__ import annotations

import csv
import functools
import time

import numpy as np

from ocp.grid import Grid
from ocp.sweep_store import SweepStore
from problems.gaits.table_schedule import FIRST_PASS_S, choose, run_table, tried_starts

GRID = Grid.of(a=[0.0, 1.0, 2.0], b=[0.0, 1.0, 2.0])


def fake_solve(always_fails: tuple, fails_unless_from: dict, budget_s: float, point: dict, warm, hangs=(),
              progress=None):
    """Solved unless the point always fails, or needs a start from one given point; a
    point in ``hangs`` never returns in time (``progress``: the journal, unused)."""
    here = (point["a"], point["b"])
    if here in hangs:
        time.sleep(120)
    source = None if warm is None else (float(warm[0]), float(warm[1]))
    ok = here not in always_fails and (here not in fails_unless_from or source == fails_unless_from[here])
    row = {"status": "solved" if ok else "failed", "evidence": f"budget {budget_s:g} from {source}"}
    return row, (np.array(here, dtype=float) if ok else None)


def test_choose_prefers_points_away_from_failures():
    seed = (1, 1)
    solved, failed = {seed}, {(1, 0): frozenset({seed})}
    pick = choose(GRID, solved, failed, set(), seed, 600.0, near_failure_s=100.0)
    assert pick.index in {(1, 2), (0, 1), (2, 1)} and pick.budget_s == FIRST_PASS_S and not pick.retry
    assert "first pass" in pick.note
    solved |= {(1, 2), (0, 1), (2, 1), (0, 2), (2, 2)}
    pick = choose(GRID, solved, failed, set(), seed, 600.0, near_failure_s=100.0)
    assert pick.index in {(0, 0), (2, 0)} and pick.budget_s == 100.0 and "(1, 0) failed" in pick.note
    solved |= {(0, 0), (2, 0)}
    pick = choose(GRID, solved, failed, set(), seed, 600.0, near_failure_s=100.0)
    assert pick.retry and pick.index == (1, 0) and pick.source in {(0, 0), (2, 0)}
    # every solved neighbour tried: nothing left to do, unless the last attempt ran out of a cut budget
    tried = {(1, 0): frozenset({seed, (0, 0), (2, 0)})}
    assert choose(GRID, solved, tried, set(), seed, 600.0) is None
    assert choose(GRID, solved, tried, set(), seed, 600.0, exhausted={(1, 0): 600.0}) is None
    pick = choose(GRID, solved, tried, set(), seed, 600.0, exhausted={(1, 0): 200.0})
    assert pick.retry and pick.index == (1, 0) and pick.budget_s == 600.0 and "ran out of its 200 s" in pick.note


def test_ran_out_of_reads_the_last_attempt_only():
    from problems.gaits.table_schedule import ran_out_of

    out = {"evidence": "strike-release warm from (5 km/h, 0.7 m, 0 deg): failed (NLP not solved "
                       "(Maximum_WallTime_Exceeded)) || budget cut to 200 s (of 600 s): neighbour(s) (5, 0.7, 0) failed"}
    assert ran_out_of(out, 600.0) == 200.0
    assert ran_out_of({"evidence": "bent-contact not tried: the point's 600 s budget was spent"}, 600.0) == 600.0
    converged = {"evidence": "strike-release cold: failed (re-simulation error 1e-2 > 1e-4) || earlier attempt: "
                             "x (Maximum_WallTime_Exceeded) || budget 240 s (first pass)"}
    assert ran_out_of(converged, 600.0) is None


def test_tried_starts_reads_warm_from_and_evidence():
    grid = Grid.of(speed_kmh=[4.0, 5.0], step_length_m=[0.6, 0.7], slope_deg=[0.0])
    row = {"warm_from": "0;0;0", "evidence": "strike-release warm from (5 km/h, 0.7 m, 0 deg): failed | "
                                             "bent-contact warm from (9 km/h, 0.7 m, 0 deg)"}
    assert tried_starts(grid, row) == {(0, 0, 0), (1, 1, 0)}


def test_run_table_retries_and_cuts_budgets(tmp_path):
    solve = functools.partial(fake_solve, ((2.0, 1.0),), {(0.0, 0.0): (1.0, 0.0)})
    store = SweepStore(tmp_path / "t.csv", GRID, ("status", "evidence"))
    summary = run_table(GRID, solve, store, (1, 1), 600.0, workers=1, near_failure_s=50.0, first_pass_s=600.0)
    with open(tmp_path / "t.csv", newline="") as fh:
        rows = {(float(r["a"]), float(r["b"])): r for r in csv.DictReader(fh)}
    assert len(rows) == 9                                   # one row per point, retries replaced theirs
    assert rows[(0.0, 0.0)]["status"] == "solved"           # solved on retry, from (1, 0)
    assert rows[(0.0, 0.0)]["warm_from"] == "1;0" and "earlier attempt" in rows[(0.0, 0.0)]["evidence"]
    assert rows[(2.0, 1.0)]["status"] == "failed"
    for corner in ((2.0, 0.0), (2.0, 2.0)):                 # next to the failure: cut budget, said so
        assert rows[corner]["evidence"].startswith("budget 50 ") and "budget cut to 50 s" in rows[corner]["evidence"]
    assert rows[(1.0, 2.0)]["evidence"].startswith("budget 600 ")
    # 9 points + (0,0) once more + (2,1) from each of its two later-solved neighbours
    assert (summary.solved, summary.failed) == (8, 4)


def test_runs_csv_records_workers_and_load_and_migrates_old_files(tmp_path):
    """Issue 16 item 3: each table command's whole wall time with its workers and the
    machine's load; a runs.csv of the older layout is rewritten, its rows kept."""
    import datetime
    import types

    from problems.gaits.table import RUNS_COLUMNS, _log_run

    path = tmp_path / "runs.csv"
    path.write_text("started_utc,wall_time_s,computed,solved,failed,interrupted,command\n"
                    "2026-12-15T06:10:08+00:00,719.768,2,0,2,True,python -m problems.gait_table --model kneed\n")
    summary = types.SimpleNamespace(computed=3, solved=2, failed=1, interrupted=False)
    _log_run(path, datetime.datetime(2026, 12, 15, 8, 0, tzinfo=datetime.timezone.utc), 12.5, summary,
             ["--model", "kneed"], 1, (7.25, 7.0, 6.0))
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == RUNS_COLUMNS and len(rows) == 2
    assert rows[0]["wall_time_s"] == "719.768" and rows[0]["workers"] == "" and rows[0]["command"].endswith("kneed")
    assert rows[1]["workers"] == "1" and rows[1]["load_start"] == "7.2" and float(rows[1]["load_end"]) >= 0
    assert rows[1]["wall_time_s"] == "12.500" and rows[1]["computed"] == "3"


def test_a_search_past_its_hard_limit_is_ended_and_recorded(tmp_path):
    """With the journal the 1.75-s limit counts from the worker's start of the point, so a
    worker still importing under load does not end a point that returns at once."""
    solve = functools.partial(fake_solve, (), {}, hangs=((2.0, 2.0),))
    store = SweepStore(tmp_path / "t.csv", GRID, ("status", "reason", "evidence"))
    start = time.perf_counter()
    summary = run_table(GRID, solve, store, (1, 1), 0.5, workers=1, hard_extra_s=1.0, first_pass_s=0.5, journal=True)
    assert time.perf_counter() - start < 60
    with open(tmp_path / "t.csv", newline="") as fh:
        rows = {(float(r["a"]), float(r["b"])): r for r in csv.DictReader(fh)}
    # (2, 2) is tried from its first solved neighbour, then once more from the other one
    assert len(rows) == 9 and (summary.solved, summary.failed) == (8, 2)
    assert rows[(2.0, 2.0)]["status"] == "failed" and "over the hard limit 2 s" in rows[(2.0, 2.0)]["evidence"]


def test_prior_points_start_first_from_their_own_earlier_optimum(tmp_path):
    """--warm-table: a point the earlier table solved starts from that optimum (source
    None, the payload passed as its warm start) before any neighbour continuation."""
    seed = (1, 1)
    pick = choose(GRID, {seed}, {}, set(), seed, 600.0, prior=frozenset({(2, 2), (0, 1)}))
    assert pick.index == (0, 1) and pick.source is None and "earlier table's optimum" in pick.note
    assert choose(GRID, {seed, (0, 1), (2, 2)}, {}, set(), seed, 600.0, prior=frozenset({(2, 2), (0, 1)})).source \
        is not None                                 # all recomputed: back to neighbour continuation
    store = SweepStore(tmp_path / "table.csv", GRID, ("status", "evidence"))
    prior = {idx: np.array(list(GRID.point(idx).values()), dtype=float) for idx in GRID.indices()}
    summary = run_table(GRID, functools.partial(fake_solve, (), {}), store, seed, 600.0, prior=prior)
    assert summary.solved == len(prior)
    rows = list(csv.DictReader(open(tmp_path / "table.csv")))
    assert all(r["warm_from"] == "" and "earlier table's optimum" in r["evidence"] for r in rows)
    # each point's warm start was its own earlier payload
    assert all(r["evidence"].startswith(f"budget 120 from ({float(r['a'])}, {float(r['b'])})") for r in rows)


def _loaded_slowly(seconds: float):
    time.sleep(seconds)                     # runs in the worker as the solve is unpickled
    return functools.partial(fake_solve, (), {})


class SlowToLoad:
    """A solve that takes ``seconds`` to unpickle in the worker: a worker importing the
    package on a loaded machine."""

    def __init__(self, seconds: float):
        self.seconds = seconds

    def __reduce__(self):
        return _loaded_slowly, (self.seconds,)


def test_the_hard_limit_does_not_count_the_workers_start(tmp_path):
    """A point whose worker needs 2 s before it can start is not ended by a 1.25-s hard
    limit (1.5 x 0.5 s + 0.5 s): the limit counts from the worker's start of the point."""
    grid = Grid.of(a=[0.0], b=[0.0])
    store = SweepStore(tmp_path / "t.csv", grid, ("status", "reason", "evidence"))
    start = time.perf_counter()
    summary = run_table(grid, SlowToLoad(2.0), store, (0, 0), 0.5, workers=1, hard_extra_s=0.5, first_pass_s=0.5,
                        journal=True)
    assert time.perf_counter() - start >= 2.0
    with open(tmp_path / "t.csv", newline="") as fh:
        (row,) = list(csv.DictReader(fh))
    assert (summary.solved, summary.failed) == (1, 0) and row["status"] == "solved", row
