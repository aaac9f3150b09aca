"""``problems.gaits.table_starts``: the starts an unsolved row was tried from, how far each
ladder got (its furthest converged rung's projection on the line source -> point, in
rung units), and gaits-nlp's relaxed-damper reason, on hand-made evidence."""

from __future__ import annotations

import pytest

from problems.gaits.table_edge import DAMPERS
from problems.gaits.table_starts import attempts, fraction, reasons


def test_fraction_is_the_projection_in_rung_units():
    start, goal = (5.0, 0.9, -2.15), (5.0, 0.9, -4.3)
    assert fraction(start, goal, start) == 0.0 and fraction(start, goal, goal) == pytest.approx(1.0)
    assert fraction(start, goal, (5.0, 0.9, -3.225)) == pytest.approx(0.5)
    # a diagonal: 0.25 km/h and 0.05 m are one rung unit each, so (4.75, 0.75) is half way to (5, 0.8)
    assert fraction((4.5, 0.7, 0.0), (5.0, 0.8, 0.0), (4.75, 0.75, 0.0)) == pytest.approx(0.5)


def test_attempts_name_each_start_and_what_it_gave():
    ladder = ("strike-release ladder from (5 km/h, 0.9 m, -2.15 deg) in 4 rungs: (5 km/h, 0.9 m, -2.6875 deg) IPOPT "
              "Solve_Succeeded, 43 iterations, 9.3 s; (5 km/h, 0.9 m, -3.225 deg) IPOPT Solved_To_Acceptable_Level, 32 "
              "iterations, 7.8 s; (5 km/h, 0.9 m, -3.7625 deg) IPOPT Infeasible_Problem_Detected, 87 iterations, 20.4 s: "
              "stopped after 3 solves; then bent-contact from (5 km/h, 0.9 m, -3.225 deg), converted | bent-contact "
              "ladder from (5 km/h, 0.9 m, -3.225 deg) in 2 rungs: (5 km/h, 0.9 m, -3.7625 deg) IPOPT "
              "Maximum_Iterations_Exceeded, 120 iterations, 28.7 s: stopped after 1 solves | ladder retry stage from "
              "(5, 0.9, -2.15), 1.5 weighted grid steps, attempt 1 of 1")
    first = ("earlier attempt: strike-release warm from (5 km/h, 0.9 m, -2.15 deg) with its multipliers: failed (NLP not "
             "solved (Maximum_WallTime_Exceeded)), cost 0.2, 0 iterations, IPOPT Maximum_WallTime_Exceeded | bent-contact "
             "warm from the strike-release iterate, converted, of (5 km/h, 0.9 m, -2.15 deg) (there: IPOPT "
             "Solve_Succeeded): failed (transcription re-simulates with error 3.68e+00 > 1e-04), cost 0.16, 109 "
             "iterations, IPOPT Solve_Succeeded || budget cut to 120 s (of 600 s)")
    row = {"speed_kmh": "5.0", "step_length_m": "0.9", "slope_deg": "-4.3", "evidence": f"{ladder} || {first}"}
    assert attempts(row) == [
        "ladder from 5/0.9/-2.15 (converged 50 % of the way): SR stopped (Infeasible_Problem_Detected), "
        "BC stopped (Maximum_Iterations_Exceeded)",
        "first pass from 5/0.9/-2.15: SR not converged (Maximum_WallTime_Exceeded), BC another orbit 3.7"]


def test_reasons_read_the_relaxed_damper_verdicts(tmp_path):
    bench = tmp_path / "gaits_chain.md"
    bench.write_text("\n".join([DAMPERS + " (dK1 >= -10)", "",
                                "| km/h, m, deg | table | relaxed chain | verdict | dK1, dTo | J/kg | raising |",
                                "|---|---|---|---|---|---|---|",
                                "| 3,0.7,-4.3 | failed | r | solved, transcription 4.6e-06 on 54 | -0.003, -0.549 | "
                                "+0.011, +0.105, -0.025 | - |",
                                "| 3.5,0.7,-4.3 | failed | r | failed, transcription 2.3 on 122 | 0.00177, -0.454 | - | - |"]),
                     encoding="utf-8")
    rows = [{"speed_kmh": s, "step_length_m": "0.7", "slope_deg": "-4.3", "status": "failed"} for s in ("3", "3.5")]
    found = reasons(bench, rows)
    assert found[(3.0, 0.7, -4.3)].startswith("walks relaxed only with dK1 = -0.003 and dTo = -0.549 < 0")
    assert "+0.011, +0.105, -0.025 J/kg per step" in found[(3.0, 0.7, -4.3)]
    assert found[(3.5, 0.7, -4.3)] == "does not walk even with the dampers relaxed: transcription 2.3 on 122"
    assert reasons(tmp_path / "none.md", rows) == {}
    why = tmp_path / "gaits_chain_why.md"
    why.write_text("# x\n| 3.5,0.7,-4.3 | not this table |\n## Per row\n\n| km/h, m, deg | reason |\n|---|---|\n"
                   "| 3.5,0.7,-4.3 | swing foot under the ground between nodes, -3 mm |\n## next\n| 3,0.7,-4.3 | no |\n",
                   encoding="utf-8")
    both = reasons(bench, rows, why)
    assert both[(3.5, 0.7, -4.3)].endswith("on 122; swing foot under the ground between nodes, -3 mm")
    assert both[(3.0, 0.7, -4.3)] == found[(3.0, 0.7, -4.3)]
