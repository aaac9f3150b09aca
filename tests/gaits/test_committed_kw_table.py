"""Issue 16 item 2 on the committed Kneed Walker table (results/gaits/kneed/table.csv):
every solved row passes both gates, every failed row carries evidence, and the target
(>= 95 % of the 9 x 6 x 5 grid solved) is recorded as a strict xfail with the measured
count until it is met."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

GAITS = Path(__file__).resolve().parents[2] / "results" / "gaits"
TABLE = GAITS / "kneed" / "table.csv"
RUN = GAITS / "runs" / "kneed_f088345" / "table.csv"
"""The labelled from-scratch run at the table code version f088345 (not the committed table)."""
GRID_POINTS = 9 * 6 * 5


def _rows(table: Path = TABLE) -> list[dict]:
    if not table.exists():
        pytest.skip(f"no {table}")
    with open(table, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("table", [TABLE, RUN], ids=["kneed", "run-f088345"])
def test_solved_rows_pass_both_gates(table):
    solved = [r for r in _rows(table) if r["status"] == "solved"]
    assert solved
    for r in solved:
        assert float(r["resim_error"]) <= 1e-4 and float(r["transcription_error"]) <= 1e-4
        assert abs(float(r["speed_resim_kmh"]) / float(r["speed_kmh"]) - 1) <= 1e-3
        assert abs(float(r["step_resim_m"]) / float(r["step_length_m"]) - 1) <= 1e-3


def _without_evidence(rows: list[dict]) -> list[tuple[str, str, str]]:
    """Unsolved rows with no reason or evidence, a crashed search, or a search ended by the
    hard limit before any knee sequence's result was noted."""
    return [(r["speed_kmh"], r["step_length_m"], r["slope_deg"]) for r in rows if r["status"] != "solved" and (
        not r["reason"] or not r["evidence"] or r["status"].startswith("error")
        or "no candidate's result" in r["evidence"].split("earlier attempt:")[0])]


@pytest.mark.parametrize("table", [TABLE, RUN], ids=["kneed", "run-f088345"])
def test_every_unsolved_row_carries_evidence(table):
    """Item 2: each unsolved row says which knee sequences and starts were tried and what
    each gave (or, ended at the hard limit, the worker's journal of them). The committed
    table's 10 rows without it (session 9: 9 pre-journal hard-limit rows and a
    ZeroDivisionError crash) were re-run by --evidence-retry in session 10."""
    rows = _rows(table)
    missing = _without_evidence(rows)
    assert not missing, f"{len(missing)} of {sum(r['status'] != 'solved' for r in rows)} unsolved rows: {missing}"


def test_every_grid_point_has_a_row_and_none_crashed():
    """The committed table is complete (session 10: the 22 +4.3 deg points session 9 did
    not reach computed by --complete) and no search crashed (the judge's zero-period guard)."""
    rows = _rows()
    points = {(r["speed_kmh"], r["step_length_m"], r["slope_deg"]) for r in rows}
    assert len(rows) == len(points) == GRID_POINTS
    assert not [r for r in rows if r["status"] not in ("solved", "failed")]


LADDER = re.compile(r"ladder from \(([-+0-9.e]+) km/h, ([-+0-9.e]+) m, ([-+0-9.e]+) deg\) at gait code [0-9a-f]{12}")


def test_retry_stage_rows_name_their_method_and_code_version():
    """Rows of the touch retry stage (``problems.gaits.table_touch``) and of the ladder
    retry stage (``problems.gaits.table_ladder``) say so and at which gait code; a gait the
    touch solved names the touched sequence in ``candidates``; a ladder's row names its
    source, a point solved before the ladder started, and its evidence the rungs."""
    rows = _rows()
    methods = {r.get("point_method", "") for r in rows}
    assert all(m == "" or re.fullmatch(r"search\+touch at gait code [0-9a-f]{12}", m) or LADDER.fullmatch(m)
               for m in methods), methods
    for r in rows:
        if (found := LADDER.fullmatch(r.get("point_method", ""))):
            assert r["evidence"].startswith(("strike-release ladder from (", "bent-contact ladder from (")), r
            assert f"ladder retry stage from ({', '.join(found.groups())})" in r["evidence"]
    for r in rows:
        if r["status"] == "solved" and "+touch:solved" in r["candidates"]:
            assert r.get("point_method", "").startswith("search+touch") and "by the touch retry" in r["evidence"]


SETTINGS = ("method", "intervals", "knee_sequence_setting", "max_iter", "max_point_s", "ipopt_tol",
            "ipopt_constraint_tol", "resim_tol", "target_rtol", "package_version", "control_bounds")


def test_every_row_was_computed_with_the_same_settings():
    """One table, one NLP: every row records the same method, mesh, knee-sequence setting,
    caps, tolerances, package version and control bounds (issue 16 item 7)."""
    rows = _rows()
    for name in SETTINGS:
        assert len({r[name] for r in rows}) == 1, name
    assert "dK1=0.0:10.0" in rows[0]["control_bounds"]


def test_the_run_records_one_code_version_and_policy_per_row():
    """The from-scratch run (issue 16 item 7): every row names the gait code's commit and
    the point policy, the same in every row, with the committed table's other settings."""
    rows, committed = _rows(RUN), _rows()
    assert {r["gait_code"] for r in rows} == {"f088345fbd54"}
    assert {r["point_policy"] for r in rows} == {"warm-no-cold-fallback"}
    for name in SETTINGS:
        assert {r[name] for r in rows} == {committed[0][name]}, name


@pytest.mark.xfail(strict=True, reason="measured on the committed table (one code version but the touch and ladder stages' rows, gait code of 16fd24c = "
                                       "5190d66, plus session 10's zero-period guards of the judge; computed 12:06-18:42 "
                                       "UTC with 1 worker, completed in sessions 9 and 10 with 2, on a shared 2-core "
                                       "machine): 245 of 270 grid points solved (91 %, 8 of them by the touch retry stage of sessions 10, 11 "
                                       "and 13 and 72 by the ladder retry stage of sessions 11-16, each at its own gait code; 270 computed, "
                                       "every unsolved row with its evidence); by slope -4.3/-2.15/0/+2.15/+4.3: 37/47/53/54/54 "
                                       "(python -m problems.gaits.table_ladder results/gaits/kneed --summary; "
                                       "results/README.md). The from-scratch run at f088345 "
                                       "(results/gaits/runs/kneed_f088345, 2 workers, 52 min in slot 1): 100 of 270")
def test_at_least_95_percent_of_the_grid_is_solved():
    solved = sum(r["status"] == "solved" for r in _rows())
    assert solved >= 0.95 * GRID_POINTS, f"{solved} of {GRID_POINTS} solved"
