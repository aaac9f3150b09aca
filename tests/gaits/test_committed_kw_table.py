"""Issue 16 item 2 on the committed Kneed Walker table (results/gaits/kneed/table.csv):
every solved row passes both gates, every failed row carries evidence, and the target
(>= 95 % of the 9 x 6 x 5 grid solved) is recorded as a strict xfail with the measured
count until it is met."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

TABLE = Path(__file__).resolve().parents[2] / "results" / "gaits" / "kneed" / "table.csv"
GRID_POINTS = 9 * 6 * 5


def _rows() -> list[dict]:
    if not TABLE.exists():
        pytest.skip("no committed KW table")
    with open(TABLE, newline="") as fh:
        return list(csv.DictReader(fh))


def test_solved_rows_pass_both_gates_and_failed_rows_carry_evidence():
    rows = _rows()
    solved = [r for r in rows if r["status"] == "solved"]
    assert solved
    for r in solved:
        assert float(r["resim_error"]) <= 1e-4 and float(r["transcription_error"]) <= 1e-4
        assert abs(float(r["speed_resim_kmh"]) / float(r["speed_kmh"]) - 1) <= 1e-3
        assert abs(float(r["step_resim_m"]) / float(r["step_length_m"]) - 1) <= 1e-3
    for r in rows:
        if r["status"] != "solved":
            assert r["reason"] and r["evidence"], (r["speed_kmh"], r["step_length_m"], r["slope_deg"])


@pytest.mark.xfail(strict=True, reason="measured at the 09:58 UTC stop: 121 of 270 grid points solved (45 %; 138 computed), "
                                       "the +4.3 deg row has no gait of the thesis family (results/README.md)")
def test_at_least_95_percent_of_the_grid_is_solved():
    solved = sum(r["status"] == "solved" for r in _rows())
    assert solved >= 0.95 * GRID_POINTS, f"{solved} of {GRID_POINTS} solved"
