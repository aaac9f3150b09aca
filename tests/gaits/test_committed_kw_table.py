"""Issue 16 item 2 on the committed Kneed Walker table (results/gaits/kneed/table.csv):
every solved row passes both gates, every failed row carries evidence, and the target
(>= 95 % of the 9 x 6 x 5 grid solved) is recorded as a strict xfail with the measured
count until it is met."""

from __future__ import annotations

import csv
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
def test_solved_rows_pass_both_gates_and_failed_rows_carry_evidence(table):
    rows = _rows(table)
    solved = [r for r in rows if r["status"] == "solved"]
    assert solved
    for r in solved:
        assert float(r["resim_error"]) <= 1e-4 and float(r["transcription_error"]) <= 1e-4
        assert abs(float(r["speed_resim_kmh"]) / float(r["speed_kmh"]) - 1) <= 1e-3
        assert abs(float(r["step_resim_m"]) / float(r["step_length_m"]) - 1) <= 1e-3
    for r in rows:
        if r["status"] != "solved":
            assert r["reason"] and r["evidence"], (r["speed_kmh"], r["step_length_m"], r["slope_deg"])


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


@pytest.mark.xfail(strict=True, reason="measured on the committed table (one code version, gait code of 16fd24c; "
                                       "computed 12:06-12:45, 14:45-15:55 and 17:40-18:42 UTC, 1 worker on a shared "
                                       "2-core machine): 153 of 270 grid points solved (57 %; 209 computed, 56 failed "
                                       "with their reasons); 13 points below +4.3 deg have no solved neighbour (not "
                                       "reached by continuation); of the +4.3 deg column 6 computed, 0 solved, 48 not "
                                       "reached (summary.json of python -m problems.gait_table --model kneed "
                                       "--report-only; results/README.md). The from-scratch run at f088345 "
                                       "(results/gaits/runs/kneed_f088345, 2 workers, 52 min in slot 1): 100 of 270")
def test_at_least_95_percent_of_the_grid_is_solved():
    solved = sum(r["status"] == "solved" for r in _rows())
    assert solved >= 0.95 * GRID_POINTS, f"{solved} of {GRID_POINTS} solved"
