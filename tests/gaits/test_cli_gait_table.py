"""The gait-table CLI on a small AW grid: outputs, resume, bad input."""

from __future__ import annotations

import csv
import subprocess
import sys

import pytest

from problems.gaits import table as gait_table
from problems.gaits.walkers import AUTO_CANDIDATES


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_small_table_report_and_resume(tmp_path, capsys):
    args = ["--model", "anthropomorphic", "--speeds", "3:5:3", "--step-lengths", "0.6:0.8:3",
            "--out", str(tmp_path), "--workers", "1", "--no-progress", "--nodes", "30"]
    assert gait_table.main(args) == 0
    table = rows(tmp_path / "table.csv")
    assert len(table) == 9
    assert {r["status"] for r in table} <= {"solved", "failed"}
    solved = [r for r in table if r["status"] == "solved"]
    assert len(solved) >= 8
    assert all(float(r["resim_error"]) < 1e-4 for r in solved)
    # every point but the seed was warm-started from a neighbour
    assert sum(1 for r in table if r["warm_from"]) == 8
    for name in ("table.tex", "summary.json", "fig3_3_controls.png", "fig3_4_impulse_fit.png"):
        assert (tmp_path / name).exists(), name
    tex = (tmp_path / "table.tex").read_text()
    assert r"\begin{longtable}" in tex and rf"\label{{tab:gaits-{tmp_path.name}}}" in tex
    # rerun: nothing is recomputed
    capsys.readouterr()
    assert gait_table.main(args + ["--no-report"]) == 0
    assert "solved 0, failed 0, skipped 9" in capsys.readouterr().out
    assert len(rows(tmp_path / "table.csv")) == 9


@pytest.mark.slow
def test_bad_axes_exit_2(tmp_path):
    for bad in (["--speeds", "3:5"], ["--speeds", "-1:5:3"], ["--workers", "0"], ["--slopes", "50:50:1"]):
        result = subprocess.run([sys.executable, "-m", "problems.gait_table", "--model", "kneed", *bad,
                                 "--out", str(tmp_path / "t")], capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, bad
        assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
        assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_small_kneed_table_with_auto_knee_sequences(tmp_path):
    """Two level KW points with knee sequence auto: both solved, the winning sequence and
    every candidate recorded; a rerun resumes with nothing to compute."""
    out = tmp_path / "kw"
    args = [sys.executable, "-m", "problems.gait_table", "--model", "kneed", "--speeds", "5:5.5:2",
            "--step-lengths", "0.7:0.7:1", "--slopes", "0:0:1", "--knee-sequence", "auto", "--workers", "1",
            "--no-progress", "--no-report",
            "--out", str(out)]
    first = subprocess.run(args, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    with open(out / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and all(r["status"] == "solved" for r in rows), rows
    for r in rows:
        assert r["knee_sequence"] in AUTO_CANDIDATES
        entries = dict(e.split(":", 1) for e in r["candidates"].split())
        assert set(entries) == set(AUTO_CANDIDATES)
        assert entries[r["knee_sequence"]].startswith("solved:")
        assert float(entries[r["knee_sequence"]].split(":")[1]) == pytest.approx(float(r["cost"]), rel=1e-5)
    again = subprocess.run(args, capture_output=True, text=True)
    assert again.returncode == 0 and "(2 already done)" in again.stderr
