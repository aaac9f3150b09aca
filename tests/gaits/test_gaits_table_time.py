"""Issue 16 item 3: the table time split is read from the rows' own journal (seconds,
candidates, evidence, warm_from), and the budget projection follows its stated rules;
hand-made rows with known answers, and the committed KW table's totals."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from problems.gaits.table_time import first_sequence_end, main, projection, start_kind, winner

ROOT = Path(__file__).resolve().parents[2]


def row(status="solved", seconds=10.0, evidence="", warm_from="", candidates="", knee="strike-release",
        point=(5.0, 0.7, 0.0)):
    return {"status": status, "seconds": str(seconds), "evidence": evidence, "warm_from": warm_from,
            "candidates": candidates, "knee_sequence": knee, "speed_kmh": str(point[0]),
            "step_length_m": str(point[1]), "slope_deg": str(point[2])}


def test_start_kinds_and_outcomes():
    along_slope = row(evidence="strike-release warm from (5 km/h, 0.7 m, 2.15 deg) with its multipliers: solved",
                      warm_from="4;2;3")
    assert start_kind(along_slope) == "neighbour (slope)"
    assert start_kind(row(evidence="x || warm from the earlier table's optimum at this point, budget 120 s")) \
        == "earlier optimum"
    assert start_kind(row(evidence="strike-release cold: solved")) == "cold"
    assert start_kind(row(evidence="x || no solved grid neighbour: warm from the nearest solved point (5, 1, 0), "
                                   "2 grid steps away", warm_from="4;5;2")) == "nearest (2+ steps)"
    assert winner(row(candidates="strike-release:failed:0.07 bent-contact:solved:0.09", knee="bent-contact")) \
        == "bent-contact after strike-release failed"
    assert winner(row(status="failed")) == "failed"
    out = row("failed", evidence="strike-release warm from (5 km/h, 0.7 m, 2.15 deg): failed (NLP not solved "
                                 "(Maximum_WallTime_Exceeded)), IPOPT Maximum_WallTime_Exceeded | bent-contact ...")
    assert first_sequence_end(out) == "out of time"
    conv = row("failed", evidence="strike-release warm from (3 km/h, 0.6 m, 0 deg): failed (transcription re-simulates "
                                  "with error 1.9e-01 > 1e-04), cost 0.03, 18 iterations, IPOPT Solve_Succeeded | bent")
    assert first_sequence_end(conv) == "converged, judged failed"
    assert first_sequence_end(row("error: ZeroDivisionError: float division by zero", evidence="budget 120 s")) \
        == "crashed"


def test_projection_rules():
    rows = [row(seconds=20.0), row(seconds=100.0),
            row("failed", 150.0, "strike-release ...: failed (NLP not solved (Maximum_WallTime_Exceeded)) || budget 120 s"),
            row("failed", 40.0, "strike-release ...: failed (transcription re-simulates with error 1 > 1e-4), "
                                "IPOPT Solve_Succeeded")]
    lost, total = projection(rows, 60.0)
    # 20 kept, 100 > 60 lost (costs 60), 150 * 60/120 = 75, 40 < hard limit 150
    assert lost == 1 and total == pytest.approx(20 + 60 + 75 + 40)
    assert projection(rows, 120.0) == (0, pytest.approx(20 + 100 + 150 + 40))


def test_committed_kw_table_split(tmp_path):
    out = tmp_path / "split.md"
    assert main([str(ROOT / "results/gaits/kneed"), "--out", str(out)]) == 0
    text = out.read_text()
    with open(ROOT / "results/gaits/kneed/table.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    solved = sum(r["status"] == "solved" for r in rows)
    assert f"{len(rows)} rows of 270: {solved} solved, {len(rows) - solved} failed" in text
    assert "| 150 | 0 |" in text or max(float(r["seconds"]) for r in rows if r["status"] == "solved") > 150


def test_missing_table_is_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main([str(tmp_path / "none"), "--out", str(tmp_path / "x.md")])
    assert exit_.value.code == 2 and not (tmp_path / "x.md").exists()
    assert capsys.readouterr().err.startswith("error: ")
