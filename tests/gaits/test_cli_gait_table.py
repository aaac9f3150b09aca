"""The gait-table CLI on a small AW grid: outputs, resume, bad input."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys

import pytest

from problems.gaits import table as gait_table
from problems.gaits.walkers import AUTO_CANDIDATES


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_small_table_report_and_resume(aw_small_table, aw_small_table_args, tmp_path, capsys):
    """The session's small AW table (2 x 2 points, tests/gaits/conftest.py; this test
    computed its own 3 x 3 table on 30 intervals before: the same properties), resumed in a
    copy so that the session's table stays as computed for the other files."""
    out = tmp_path / aw_small_table[0].name      # same name: table.tex is labelled by the directory
    shutil.copytree(aw_small_table[0], out)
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


def test_kneed_point_with_auto_knee_sequences_records_the_winner_and_every_candidate(monkeypatch):
    """A KW table point with knee sequence auto (the table's search with stand-in solves and
    verdicts: the cheaper converged candidate is judged first and wins): the row names the
    winning sequence and every candidate with its status and cost, the winner's equal to the
    row's (both warm from a neighbour's payload of both sequences). (It ran a real cold KW table point in a subprocess, 199-218 s of this file's 370 s
    under load 10; the AW table above is the end-to-end run, the committed KW table's rows
    are the real KW searches: tests/gaits/test_committed_kw_table.py.)"""
    import dataclasses

    import numpy as np

    from ocp.solve import Solution
    from problems.gaits import table_points

    @dataclasses.dataclass
    class Verdict:
        request: object
        status: str
        reason: str
        solution: Solution

    costs = {"free": 0.0303, "strike-release": 0.0512}

    def search(candidate, w, warm_request, options, cold_fallback, refinements, warm_duals=None):
        cost = costs[candidate.knee_sequence]
        return candidate, None, None, Solution(True, "Solve_Succeeded", cost, 40, 1.0, 0.0, {}, np.full(3, cost),
                                               np.zeros(0), np.zeros(0))

    monkeypatch.setattr(table_points, "build_nlps", lambda config, point: None)   # (stand-in searches)
    monkeypatch.setattr(table_points, "search", search)
    monkeypatch.setattr(table_points, "judge", lambda r, m, p, s: Verdict(r, "solved", "", s))
    monkeypatch.setattr(table_points, "Gait", Verdict)
    monkeypatch.setattr(table_points, "gait_row", lambda gait, model: {"status": gait.status, "cost": gait.solution.cost})
    config = table_points.TableConfig("kneed", "radau5", 54, "auto")
    neighbour = {"speed_kmh": 5.5, "step_length_m": 0.7, "slope_deg": 0.0}
    warm = table_points.pack_payload(neighbour, [search(dataclasses.replace(
        table_points.point_request(config, neighbour), knee_sequence=k), *[None] * 5)[3] for k in AUTO_CANDIDATES])
    row, payload = table_points.solve_point(config, {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}, warm)
    assert row["status"] == "solved" and row["knee_sequence"] == "free" and payload is not None
    entries = dict(e.split(":", 1) for e in row["candidates"].split())
    assert set(entries) == set(AUTO_CANDIDATES)
    assert entries["free"] == "solved:0.0303" and entries["strike-release"] == "not-judged:0.0512"
    assert float(entries[row["knee_sequence"]].split(":")[1]) == pytest.approx(row["cost"], rel=1e-5)
    assert "strike-release warm from (5.5 km/h, 0.7 m, 0 deg): IPOPT Solve_Succeeded, cost 0.0512, not judged" \
        in row["evidence"]
