"""problems.gaits.slope_reach (issue 16 item 2: how far uphill each solved KW gait can be
continued, with the bound multipliers on the way): the slope ladder's order (steps, cap at
the top, one halving after a failure), the climb with a stand-in search (warm payload
passed on from the last solved step, stop at the deadline without a result), the summary
line, and bad input as a one-line error with exit 2 and nothing written."""

from __future__ import annotations

import math
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from problems.gaits.slope_reach import climb, ladder_next, main, summary_line
from problems.gaits.table_points import TableConfig, unpack_payload_sources

KNEED = Path(__file__).resolve().parents[2] / "results" / "gaits" / "kneed"
CONFIG = TableConfig("kneed", "radau5", 54, "thesis", 300, 600.0)


def test_ladder_steps_up_caps_at_the_top_and_halves_after_a_failure():
    assert ladder_next(2.15, None, 0.5, 4.3, 1) == pytest.approx(2.65)
    assert ladder_next(4.15, None, 0.5, 4.3, 1) == pytest.approx(4.3)
    assert ladder_next(4.3, None, 0.5, 4.3, 1) is None
    assert ladder_next(2.65, 3.15, 0.5, 4.3, 1) == pytest.approx(2.9)
    assert ladder_next(2.65, 3.15, 0.5, 4.3, 0) is None


def _stand_in(solves_up_to: float, calls: list, axis: str = "slope_deg"):
    """search_point stand-in: solved (strike-release) up to ``solves_up_to`` on ``axis``, failed above."""
    def search(config, point, warm):
        calls.append((point[axis], unpack_payload_sources(warm)[0][axis], config.max_point_s))
        ok = point[axis] <= solves_up_to + 1e-9
        solution = SimpleNamespace(w=np.full(3, point[axis]), lam_g=np.zeros(0), lam_x=np.zeros(0),
                                   cost=0.1 * point[axis])
        gait = SimpleNamespace(status="solved" if ok else "failed", reason="" if ok else "IPOPT: Infeasible",
                               request=SimpleNamespace(knee_sequence="strike-release"), solution=solution)
        return gait, [None, None], ["not tried: stand-in", "not tried: stand-in"], [None, None]
    return search


def _payload(slope: float) -> np.ndarray:
    return np.array([5.0, 0.7, slope, 2, 3, 1.0, 1.0, 1.0, 0])


def test_climb_passes_each_solved_step_on_and_stops_after_the_halving():
    calls = []
    start = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 2.15}
    report = climb(CONFIG, start, _payload(2.15), 0.5, 4.3, 1, 60.0, math.inf, search=_stand_in(2.7, calls))
    assert [c[0] for c in calls] == pytest.approx([2.65, 3.15, 2.9])
    assert [c[1] for c in calls] == pytest.approx([2.15, 2.65, 2.65])     # warm from the last solved step
    assert all(c[2] == 60.0 for c in calls)                                # the step budget
    assert report["highest_solved_deg"] == pytest.approx(2.65)
    assert report["lowest_failed_deg"] == pytest.approx(2.9)
    assert [s["status"] for s in report["steps"]] == ["solved", "failed", "failed"]
    line = summary_line(report)
    assert "highest solved +2.65 deg" in line and "failed at +2.9 deg" in line


def test_climb_along_the_speed_keeps_the_slope_and_reports_km_per_h():
    calls = []
    start = {"speed_kmh": 4.0, "step_length_m": 0.5, "slope_deg": 4.3}
    report = climb(CONFIG, start, np.array([4.0, 0.5, 4.3, 2, 3, 1.0, 1.0, 1.0, 0]), 0.5, 7.0, 1, 60.0, math.inf,
                   search=_stand_in(4.6, calls, "speed_kmh"), axis="speed_kmh")
    assert [c[0] for c in calls] == pytest.approx([4.5, 5.0, 4.75])
    assert [c[1] for c in calls] == pytest.approx([4.0, 4.5, 4.5])
    assert report["axis"] == "speed_kmh" and all(s.keys() >= {"speed_kmh"} for s in report["steps"])
    assert (report["highest_solved_kmh"], report["lowest_failed_kmh"]) == pytest.approx((4.5, 4.75))
    assert "highest solved 4.5 km/h, failed at 4.75 km/h" in summary_line(report)


def test_climb_at_the_deadline_returns_nothing():
    calls = []
    start = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 2.15}
    assert climb(CONFIG, start, _payload(2.15), 0.5, 4.3, 1, 60.0, time.perf_counter() + 30.0,
                 search=_stand_in(9.0, calls)) is None
    assert calls == []


@pytest.mark.parametrize("argv, message", [
    (["--start", "5,0.7"], "expected three finite numbers"),
    (["--start", "5,0.7,9"], "no stored optimum"),
    (["--start", "5,0.7,2.15", "--step", "0"], "--step"),
    (["--start", "5,0.7,2.15", "--to", "2"], "--to 2 must be above"),
    (["--start", "5,0.7,2.15", "--axis", "speed", "--to", "5"], "above every start point's speed"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys, tmp_path):
    if not (KNEED / "table.csv").exists():
        pytest.skip("no committed KW table")
    with pytest.raises(SystemExit) as exc:
        main(argv + ["--table", str(KNEED), "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_winner_only_repacks_the_winning_iterate_and_its_multipliers():
    from problems.gaits.slope_reach import winner_only
    from problems.gaits.table_points import pack_payload, unpack_duals
    point = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 2.15}
    sr = SimpleNamespace(w=np.arange(4.0), lam_g=np.array([7.0, 8.0]), lam_x=np.array([9.0, 1.0, 2.0, 3.0]))
    payload = pack_payload(point, [sr, None], [None, None], 0)
    one = winner_only(payload, ("strike-release", "bent-contact"), "strike-release")
    (got_point, found), duals = unpack_payload_sources(one), unpack_duals(one)
    assert got_point == point and len(found) == 1 and np.array_equal(found[0][1], sr.w)
    assert duals[0] == 0 and np.array_equal(duals[1], sr.lam_g) and np.array_equal(duals[2], sr.lam_x)
    with pytest.raises(ValueError, match="no bent-contact iterate"):
        winner_only(payload, ("strike-release", "bent-contact"), "bent-contact")


def test_committed_ladders_are_consistent_with_their_steps():
    """Each committed ladder (results/gaits/kneed/slope_reach): its highest solved slope is
    its last solved step, every solved step below the first failure, the steps rise from the
    start in the recorded step, and the settings are the table's (mesh, method, caps)."""
    import json

    from problems.gaits.stored import read_table, table_config

    files = sorted((KNEED / "slope_reach").glob("*.json"))
    if not files:
        pytest.skip("no committed slope_reach ladders")
    config = table_config(read_table(KNEED / "table.csv"), "kneed")
    for path in files:
        report = json.loads(path.read_text(encoding="utf-8"))
        slopes = [s["slope_deg"] for s in report["steps"]]
        solved = [s["slope_deg"] for s in report["steps"] if s["status"] == "solved"]
        assert slopes == sorted(slopes) and slopes[0] > report["start"]["slope_deg"], path.name
        assert all(b - a <= report["step_deg"] + 1e-9 for a, b in zip([report["start"]["slope_deg"]] + slopes, slopes))
        assert report["highest_solved_deg"] == (solved[-1] if solved else report["start"]["slope_deg"]), path.name
        if report["lowest_failed_deg"] is not None:
            assert report["lowest_failed_deg"] > report["highest_solved_deg"] and slopes[-1] == report["lowest_failed_deg"]
        settings = report["settings"]
        assert (settings["method"], settings["nodes"], settings["max_iter"]) == (config.method, config.nodes,
                                                                                config.max_iter), path.name
