"""problems.gaits.bound_check (issue 16 item 2: the binding bound in numbers): the control
block of a stored KW optimum read back through the NLP layout equals the table row's
controls (the judge's values), its bound multipliers are the ones the table stored, and
bad input is a one-line error with exit 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ocp.sweep_store import load_payload, payload_name
from problems.gaits.bound_check import candidate_line, control_block, main, parse_point, strict_json
from problems.gaits.stored import read_table, stored_control_multipliers, stored_duals, stored_iterate, table_config

KNEED = Path(__file__).resolve().parents[2] / "results" / "gaits" / "kneed"


def _row(table, point):
    hits = [k for k in range(len(table["status"]))
            if all(abs(float(table[a][k]) - v) < 1e-9 for a, v in point.items())]
    return hits[0] if hits else None


def test_control_block_reads_the_stored_optimum_and_its_multipliers():
    if not (KNEED / "table.csv").exists():
        pytest.skip("no committed KW table")
    table = read_table(KNEED / "table.csv")
    point = parse_point("5,0.7,2.15", "--point")
    k = _row(table, point)
    if k is None or table["status"][k] != "solved":
        pytest.skip("5 km/h 0.7 m +2.15 deg not solved in the committed table")
    config = table_config(table, "kneed", k)
    request, w = stored_iterate(KNEED / "table.warm", table, k, config)
    values = control_block(request, w)
    for name, value in values.items():
        assert value == pytest.approx(float(table[f"control_{name}"][k]), rel=1e-9, abs=1e-12), name
    duals = stored_duals(KNEED / "table.warm", table, k, config)[request.knee_sequence]
    assert control_block(request, duals[1]) == stored_control_multipliers(KNEED / "table.warm", table, k, config)
    assert control_block(request, np.zeros(w.size + 1)) is None     # a vector of another mesh
    assert load_payload(KNEED / "table.warm" / payload_name(point)).ndim == 1


def test_candidate_line_names_the_bound_and_its_multiplier():
    entry = {"knee_sequence": "strike-release", "start": "warm from (5 km/h, 0.7 m, 2.15 deg)", "tried": True,
             "ipopt_status": "Infeasible_Problem_Detected", "iterations": 40, "cost": 0.2,
             "controls": {"kK1": {"value": 0.0, "on_bound": "lower", "multiplier": -7.0},
                          "kH": {"value": 3.0, "on_bound": "", "multiplier": 0.0}}}
    line = candidate_line(entry)
    assert "kK1=0 (lower) multiplier -7" in line and "kH" not in line
    assert candidate_line({"knee_sequence": "bent-contact", "start": "not tried: budget spent", "tried": False}) \
        == "bent-contact: not tried: budget spent"


@pytest.mark.parametrize("argv, message", [
    (["--point", "5,0.7", "--start", "5,0.7,2.15"], "expected three finite numbers"),
    (["--point", "5,a,4.3", "--start", "5,0.7,2.15"], "as numbers"),
    (["--point", "5,0.7,4.3", "--start", "5,0.7,2.15", "--budget", "-1"], "--budget"),
    (["--point", "5,0.7,4.3", "--start", "5,0.7,9", "--table", str(KNEED)], "no stored optimum"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path):
    if "--table" not in argv:
        argv = argv + ["--table", str(KNEED)]
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--out", str(tmp_path / "x.json")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "x.json").exists()


def test_the_json_has_no_nan():
    assert strict_json({"a": [1.0, float("nan")], "b": {"c": float("inf"), "d": "x"}}) == \
        {"a": [1.0, None], "b": {"c": None, "d": "x"}}
