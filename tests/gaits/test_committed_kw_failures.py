"""Issue 16 item 2: ``problems.gaits.table_failures`` classifies what each attempt of an
unsolved row gave, and on the committed KW table every unsolved row names at least one
method it was tried with (the report reads the table only)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from problems.gaits.table_failures import main, row_summary
from problems.gaits.table_failures_parts import method_of, outcome

TABLE = Path(__file__).resolve().parents[2] / "results" / "gaits" / "kneed" / "table.csv"


def test_attempt_parts_are_classified():
    orbit = ("strike-release warm from (5 km/h, 0.5 m, -4.3 deg) with its multipliers: failed (transcription "
             "re-simulates with error 4.04e+00 > 1e-04; controls at their bounds: iota=1e-06 (lower)), cost 0.004925, "
             "25 iterations, IPOPT Solved_To_Acceptable_Level")
    assert method_of(orbit) == "first pass strike-release" and outcome(orbit) == ("another orbit", 4.04)
    near = ("bent-contact ladder from (3.5 km/h, 0.8 m, 2.15 deg) in 1 rungs: (3.5 km/h, 0.8 m, 2.15 deg) IPOPT "
            "Solve_Succeeded, 30 iterations, 9.6 s; transcription error 0.03 on 54 intervals, not refined, judged on "
            "54 intervals: failed (...), cost 0.1, IPOPT Solve_Succeeded")
    assert method_of(near) == "ladder bent-contact" and outcome(near) == ("near", 0.03)
    stopped = ("strike-release ladder from (5 km/h, 0.7 m, -4.3 deg) in 2 rungs: (5 km/h, 0.8 m, -4.3 deg) IPOPT "
               "Maximum_Iterations_Exceeded, 120 iterations, 40.6 s: stopped after 1 solves")
    assert outcome(stopped) == ("ladder stopped", None)
    assert outcome("bent-contact not tried: the point's 120 s budget was spent")[0] == "not tried"
    assert outcome("earlier attempt: strike-release not tried: this search ran out of budget")[0] == "not tried"
    # a ladder whose part ends with the other sequence's note is the ladder's outcome (it was "not tried" before)
    assert outcome(near + "; bent-contact not tried: the strike-release ladder converged at the point") == ("near", 0.03)
    assert outcome(stopped + "; bent-contact not tried: uphill (problems.gaits.table_rules)") == ("ladder stopped", None)
    assert method_of("ladder retry stage from (3.5, 0.7, 0), 1 weighted grid steps, attempt 1 of 2") is None
    summary = row_summary({"evidence": f"{stopped} || earlier attempt: {orbit}"})
    assert summary["best"] == 4.04 and summary["bounds"] == {"iota (lower)"}
    assert set(summary["methods"]) == {"ladder strike-release", "first pass strike-release"}


def test_every_unsolved_committed_row_names_a_method_and_the_report_writes(tmp_path):
    if not TABLE.exists():
        pytest.skip(f"no {TABLE}")
    with open(TABLE, newline="") as fh:
        failed = [r for r in csv.DictReader(fh) if r["status"] != "solved"]
    assert all(row_summary(r)["methods"] for r in failed), [r["evidence"][:80] for r in failed
                                                             if not row_summary(r)["methods"]]
    out = tmp_path / "failures.md"
    assert main([str(TABLE.parent), "--out", str(out)]) == 0
    text = out.read_text()
    assert f"{len(failed)} of 270 rows unsolved" in text
    assert "| +4.3 deg at 4.5-7 km/h: edge (" in text and "| slow downhill, -4.3 and -2.15 deg at 3-4 km/h: edge (" in text
    per_row = text.split("## Every unsolved row")[1].strip().splitlines()[4:]
    assert len(per_row) == len(failed) and all(line.count(" | ") == 6 for line in per_row)
    # every unsolved row names its starts (issue 16 item 2): at least one stage's start and what it gave
    assert all(" from " in line.split(" | ")[3] and "none recorded" not in line for line in per_row), per_row


def test_the_edge_reads_the_stored_optima_s_controls_as_the_table_wrote_them():
    """Independent check of ``table_edge.passive_at_optimum``'s unpacking: the passive
    controls it reads from a solved row's payload equal the row's own ``control_*``
    columns (written from the judged gait when the point was solved)."""
    if not TABLE.exists():
        pytest.skip(f"no {TABLE}")
    from ocp.sweep_store import load_payload, payload_name
    from problems.gaits.table_edge import PASSIVE, passive_at_optimum
    from problems.gaits.table_points import AXES, TableConfig

    with open(TABLE, newline="") as fh:
        solved = [r for r in csv.DictReader(fh) if r["status"] == "solved" and "+touch:" not in r["candidates"]]
    config, layouts, checked = TableConfig("kneed", "radau5", 54, "thesis"), {}, 0
    for r in solved[::20]:
        found = passive_at_optimum(config, load_payload(TABLE.parent / "table.warm" / payload_name(
            {a: float(r[a]) for a in AXES})), layouts)
        if found is None:
            continue
        checked += 1
        for name in PASSIVE:
            assert found[name][0] == pytest.approx(float(r[f"control_{name}"]), rel=1e-3, abs=1e-6), (r["speed_kmh"], name)
    assert checked >= 5


def test_a_missing_table_is_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([str(tmp_path)])
    assert exc.value.code == 2 and not list(tmp_path.iterdir())
    assert capsys.readouterr().err.count("\n") == 1


def test_reach_lines_name_the_exact_gaits_at_unsolved_rows(tmp_path):
    from problems.gaits.table_edge import reach_lines

    md = tmp_path / "reach.md"
    md.write_text("| deg | m | knee sequence | seed km/h | farthest converged km/h | exact gaits at km/h | first not "
                  "converged km/h | controls | finished |\n|---|---|---|---|---|---|---|---|---|\n"
                  "| +4.3 | 0.7 | strike-release | 3.5 | 7 | 4.5, 5 | - | dTo=0 lower (0.33) | yes |\n")
    rows = [{"slope_deg": "4.3", "step_length_m": "0.7", "speed_kmh": "4.5", "status": "failed"},
            {"slope_deg": "4.3", "step_length_m": "0.7", "speed_kmh": "5.0", "status": "solved"}]
    (line,) = reach_lines(md, rows)
    assert "exact gaits (both gates) at 4.5, 5 km/h, of them unsolved rows of this table: 4.5;" in line
    assert reach_lines(tmp_path / "missing.md", rows) == []


def test_the_bounds_column_orders_ties_by_name_not_by_set_or_row_order():
    """The auditor's LOW (session 13): the cluster table's bounds column came from sets,
    its ties in ``PYTHONHASHSEED`` order; ties are now in name order, whatever the rows' order."""
    from problems.gaits.table_failures import report

    def row(speed, bounds):
        return {"speed_kmh": str(speed), "step_length_m": "0.9", "slope_deg": "-4.3", "status": "failed",
                "evidence": "strike-release ladder from (4 km/h, 0.9 m, -4.3 deg) in 1 rungs: stopped after 1 solves; "
                            "controls at their bounds: " + ", ".join(f"{b}=0 (lower)" for b in bounds)}

    rows = [row(3.0, ["kK1", "dTo"]), row(3.5, ["kK1", "dTo", "iota"]), row(4.0, ["iota"])]
    text = report(rows, "table.csv")
    assert text == report(rows[::-1], "table.csv")
    assert "| dTo (lower) 2, iota (lower) 2, kK1 (lower) 2 |" in text


def test_the_relaxed_damper_rows_are_quoted_only_at_unsolved_rows(tmp_path):
    """``table_edge.damper_lines`` keeps the header and the rows of ``bench.gaits_chain``'s
    relaxed-damper table whose point is unsolved in the table, without the bench's 'table'
    column; nothing for a missing file or a file without that table."""
    from problems.gaits.table_edge import DAMPERS, damper_lines

    bench = tmp_path / "gaits_chain.md"
    head = "| km/h, m, deg | table | relaxed chain | verdict | dK1, dTo | J/kg | raising |"
    bench.write_text("\n".join(["# x", "| 3,0.7,-4.3 | a | b | c | d | e | f |", "", DAMPERS + " (dK1 >= -10)", "", head,
                                "|---|---|---|---|---|---|---|", "| 3,0.7,-4.3 | failed | r | solved | -0.003, -0.549 | "
                                "+0.1 | - |", "| 4,0.7,-4.3 | solved | r | solved | 0.02, -0.37 | -0.07 | - |", "## next",
                                "| 3,0.6,-4.3 | a | b | c | d | e | f |"]), encoding="utf-8")
    rows = [{"speed_kmh": s, "step_length_m": m, "slope_deg": "-4.3", "status": st}
            for s, m, st in (("3.0", "0.7", "failed"), ("4.0", "0.7", "solved"), ("3.0", "0.6", "failed"))]
    assert damper_lines(bench, rows) == ["| km/h, m, deg | relaxed chain | verdict | dK1, dTo | J/kg | raising |",
                                         "|---|---|---|---|---|---|", "| 3,0.7,-4.3 | r | solved | -0.003, -0.549 | "
                                         "+0.1 | - |"]
    assert damper_lines(tmp_path / "none.md", rows) == []
    bench.write_text("# x\n| 3,0.7,-4.3 | a | b | c | d | e | f |\n", encoding="utf-8")
    assert damper_lines(bench, rows) == []
