"""Which control bounds a table's solved optima touch (problems.gaits.stored.bound_activity):
the count that decides whether relaxing a bound keeps the table's optima (a KKT point
whose bound multipliers are zero stays one with the bound removed)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ocp.grid import Grid
from ocp.sweep_store import SettingsMismatch, SweepStore
from problems.gaits.stored import bound_activity
from problems.gaits.table import bounds_text, table_settings
from problems.gaits.table_points import TableConfig, table_fields
from problems.gaits.walkers import KNEED


def _table(rows: list[dict]) -> dict:
    names = [f"control_{c}" for c in KNEED.control_bounds]
    inside = {c: 0.5 * (lo + hi) for c, (lo, hi) in KNEED.control_bounds.items()}
    table = {n: np.array([r.get(n[len("control_"):], inside[n[len("control_"):]]) for r in rows]) for n in names}
    table["status"] = np.array([r["status"] for r in rows])
    for axis, values in (("speed_kmh", 5.0), ("step_length_m", 0.7), ("slope_deg", 0.0)):
        table[axis] = np.full(len(rows), values) + 0.1 * np.arange(len(rows))
    return table


def test_bound_activity_counts_values_on_bounds_of_solved_rows_only(tmp_path: Path):
    table = _table([{"status": "solved", "dK1": 0.0, "kK1": 3e-7},      # two on the lower bound
                    {"status": "solved", "kTo": 200.0},                 # upper bound, outside the group
                    {"status": "solved"},                               # strictly inside
                    {"status": "failed", "dTo": 0.0}])                  # not counted
    result = bound_activity(tmp_path / "table.warm", table, KNEED, group=("kK1", "dK1", "dTo"))
    assert result["solved_rows"] == 3
    assert result["rows_off_bounds"] == 1
    assert result["rows_with_multipliers"] == 0                         # no payloads stored
    assert result["per_control"]["dK1"]["at_lower"] == 1
    assert result["per_control"]["kK1"]["at_lower"] == 1
    assert result["per_control"]["kTo"]["at_upper"] == 1
    assert result["per_control"]["dTo"]["at_lower"] == 0
    assert result["group_rows_on_bound"] == 1
    assert result["bounds"]["dK1"] == [0.0, 10.0]


def test_bound_activity_value_tolerance_is_absolute(tmp_path: Path):
    table = _table([{"status": "solved", "dK1": 2e-6}])
    assert bound_activity(tmp_path / "w", table, KNEED)["per_control"]["dK1"]["at_lower"] == 0
    assert bound_activity(tmp_path / "w", table, KNEED, value_tol=1e-5)["per_control"]["dK1"]["at_lower"] == 1


def test_table_rows_record_the_control_bounds_and_other_bounds_are_refused(tmp_path: Path):
    """Issue 16 item 7: the bounds are a setting of every row; a store opened with other
    (e.g. relaxed spring) bounds refuses to mix instead of resuming."""
    grid = Grid((("speed_kmh", (5.0,)), ("step_length_m", (0.7,)), ("slope_deg", (0.0,))))
    settings = table_settings(TableConfig("kneed", "radau5", 54, "thesis"))
    assert settings["control_bounds"] == bounds_text(KNEED.control_bounds)
    assert "dK1=0.0:10.0" in settings["control_bounds"] and "iota=1e-06:2.0" in settings["control_bounds"]
    store = SweepStore(tmp_path / "table.csv", grid, table_fields(KNEED), settings=settings)
    store.append((0, 0, 0), {"status": "failed"}, None)
    relaxed = dataclasses.replace(KNEED, control_bounds={**KNEED.control_bounds, "dK1": (-10.0, 10.0)})
    with pytest.raises(SettingsMismatch, match="control_bounds="):
        SweepStore(tmp_path / "table.csv", grid, table_fields(KNEED),
                   settings={**settings, "control_bounds": bounds_text(relaxed.control_bounds)})
    assert len(SweepStore(tmp_path / "table.csv", grid, table_fields(KNEED), settings=settings).done()) == 1


def test_the_settings_column_control_bounds_is_not_a_control(tmp_path: Path, capsys):
    """control_bounds shares the control_ prefix of the control columns: --columns refuses it
    (exit 2, one line, nothing written), and the report's control list leaves it out."""
    from problems.gaits import table

    with pytest.raises(SystemExit) as exit_info:
        table.main(["--model", "kneed", "--out", str(tmp_path / "t"), "--columns", "speed_kmh,control_bounds"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown column(s) ['control_bounds']" in err
    assert not (tmp_path / "t").exists()
    assert "control_bounds" not in table_fields(KNEED) and "control_dK1" in table_fields(KNEED)


def test_warm_table_must_exist_and_differ_from_out(tmp_path: Path, capsys):
    from problems.gaits import table

    for warm, message in ((tmp_path / "none", "does not exist"), (tmp_path, "another directory than --out")):
        if warm == tmp_path:
            (tmp_path / "table.csv").write_text("speed_kmh\n")
        with pytest.raises(SystemExit) as exit_info:
            table.main(["--model", "kneed", "--out", str(tmp_path), "--warm-table", str(warm),
                        "--speeds", "5:5:1", "--step-lengths", "0.7:0.7:1", "--slopes", "0:0:1"])
        assert exit_info.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err
