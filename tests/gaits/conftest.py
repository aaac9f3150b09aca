"""Fixtures shared by the gait-table test modules (tests/gaits/test_gaits_table_*.py,
test_cli_gait_table.py): one small Anthropomorphic Walker table, computed once per test
session (per xdist worker) instead of once per module (three modules each computed their
own 4- or 9-point table)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

AW_TABLE_ARGS = ("--model", "anthropomorphic", "--speeds", "4:5:2", "--step-lengths", "0.6:0.7:2", "--nodes", "20",
                 "--workers", "1", "--no-progress")
"""The small AW table: 2 x 2 points on 20 Hermite-Simpson intervals, with its report."""


@pytest.fixture(scope="session")
def aw_small_table_args() -> list[str]:
    """The small AW table's command-line arguments (without ``--out``)."""
    return list(AW_TABLE_ARGS)


@pytest.fixture(scope="session")
def aw_small_table(tmp_path_factory) -> tuple[Path, float]:
    """(directory of the small AW table and its report, the call's wall time in s). Tests
    may rebuild its report or resume it with nothing to compute; none changes table.csv."""
    from problems.gaits import table

    out = tmp_path_factory.mktemp("aw_small_table")
    start = time.perf_counter()
    assert table.main([*AW_TABLE_ARGS, "--out", str(out)]) == 0
    return out, time.perf_counter() - start
