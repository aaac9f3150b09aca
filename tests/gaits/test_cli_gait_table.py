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
def test_small_table_report_and_resume(aw_small_table, aw_small_table_args, capsys):
    """The session's small AW table (2 x 2 points, tests/gaits/conftest.py; this test
    computed its own 3 x 3 table on 30 intervals before: the same properties)."""
    out, _ = aw_small_table
    table = rows(out / "table.csv")
    assert len(table) == 4
    assert {r["status"] for r in table} == {"solved"}
    assert all(float(r["resim_error"]) < 1e-4 for r in table)
    # every point but the seed was warm-started from a neighbour
    assert sum(1 for r in table if r["warm_from"]) == 3
    for name in ("table.tex", "summary.json", "fig3_3_controls.png", "fig3_4_impulse_fit.png"):
        assert (out / name).exists(), name
    tex = (out / "table.tex").read_text()
    assert r"\begin{longtable}" in tex and rf"\label{{tab:gaits-{out.name}}}" in tex
    # rerun: nothing is recomputed
    before = (out / "table.csv").read_bytes()
    capsys.readouterr()
    assert gait_table.main(aw_small_table_args + ["--out", str(out), "--no-report"]) == 0
    assert "solved 0, failed 0, skipped 4" in capsys.readouterr().out
    assert (out / "table.csv").read_bytes() == before


@pytest.mark.parametrize("bad", [["--speeds", "3:5"], ["--speeds", "-1:5:3"], ["--workers", "0"],
                                 ["--slopes", "50:50:1"]])
def test_bad_axes_exit_2(tmp_path, capsys, bad):
    with pytest.raises(SystemExit) as exit_info:
        gait_table.main(["--model", "kneed", *bad, "--out", str(tmp_path / "t")])
    assert exit_info.value.code == 2, bad
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_bad_axes_exit_2_from_the_command_line(tmp_path):
    """The same through ``python -m problems.gait_table`` (one case: the entry point)."""
    result = subprocess.run([sys.executable, "-m", "problems.gait_table", "--model", "kneed", "--speeds", "3:5",
                             "--out", str(tmp_path / "t")], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
    assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_small_kneed_table_with_auto_knee_sequences(tmp_path, capsys):
    """A level KW point with knee sequence auto: solved, the winning sequence and every
    candidate recorded; a rerun resumes with nothing to compute (one point: a second,
    warm-started one proved nothing more about the auto setting)."""
    out = tmp_path / "kw"
    args = ["--model", "kneed", "--speeds", "5:5:1", "--step-lengths", "0.7:0.7:1", "--slopes", "0:0:1",
            "--knee-sequence", "auto", "--workers", "1", "--no-progress", "--no-report", "--out", str(out)]
    first = subprocess.run([sys.executable, "-m", "problems.gait_table", *args], capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    with open(out / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and all(r["status"] == "solved" for r in rows), rows
    for r in rows:
        assert r["knee_sequence"] in AUTO_CANDIDATES
        entries = dict(e.split(":", 1) for e in r["candidates"].split())
        assert set(entries) == set(AUTO_CANDIDATES)
        assert entries[r["knee_sequence"]].startswith("solved:")
        assert float(entries[r["knee_sequence"]].split(":")[1]) == pytest.approx(float(r["cost"]), rel=1e-5)
    capsys.readouterr()
    assert gait_table.main(args) == 0
    assert "(1 already done)" in capsys.readouterr().err
