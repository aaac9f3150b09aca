"""bench.gaits_chain's rungs and bench.gaits_chain_report's reading of a chain report
(synthetic rows: no solve; the solves are the slot jobs whose report is committed)."""

from __future__ import annotations

import numpy as np
import pytest

from bench.gaits_chain import CHAINS, RUNGS, rungs
from bench.gaits_chain_report import exact_at_failed, markdown


def test_rungs_are_equal_at_most_the_ladders_and_end_at_the_goal():
    path = rungs((3.0, 0.6, -2.15), (3.0, 1.0, -2.15))
    assert path[-1] == (3.0, 1.0, -2.15)
    assert len(path) == 8                               # 0.4 m in 0.05 m rungs
    steps = np.diff(np.array([(3.0, 0.6)] + [p[:2] for p in path]), axis=0)
    assert np.allclose(steps, steps[0]) and np.all(np.abs(steps) <= np.array(RUNGS) + 1e-12)
    assert rungs((4.0, 0.7, -4.3), (3.0, 0.7, -4.3)) == [(3.75, 0.7, -4.3), (3.5, 0.7, -4.3), (3.25, 0.7, -4.3),
                                                          (3.0, 0.7, -4.3)]
    with pytest.raises(ValueError, match="keeps its slope"):
        rungs((4.0, 0.7, -4.3), (4.0, 0.7, -2.15))


def test_chains_keep_their_slope_and_start_off_their_points():
    for sequence, seed, points, _ in CHAINS.values():
        assert sequence in ("strike-release", "bent-contact")
        assert all(p[2] == seed[2] for p in points) and tuple(seed) not in points


def _row(point, status, grid=True, refined=None, seed=False):
    return dict(point=list(point), grid=grid, seed=seed, success=True, ipopt_status="Solve_Succeeded", iterations=9,
                wall_s=1.0, cost=0.1, controls_at_bounds={}, judge=dict(status=status, transcription_error=3e-5),
                **({"refined": refined} if refined else {}))


def test_exact_at_failed_takes_passive_exact_grid_gaits_at_failed_rows_only():
    table = dict(speed_kmh=np.array([3.0, 3.0, 3.0]), step_length_m=np.array([0.6, 0.7, 0.8]),
                 slope_deg=np.array([-2.15] * 3), status=np.array(["solved", "failed", "failed"]))
    steps = [_row((3.0, 0.6, -2.15), "solved", seed=True), _row((3.0, 0.65, -2.15), "solved", grid=False),
             _row((3.0, 0.7, -2.15), "failed", refined=dict(status="solved", intervals=81, transcription_error=2e-6,
                                                             cost=0.2, deeper=0)),
             _row((3.0, 0.8, -2.15), "failed", refined=dict(status="failed", intervals=81, transcription_error=2e-3,
                                                             cost=0.3, deeper=1))]
    relaxed = [_row((3.0, 0.8, -2.15), "solved")]
    report = {"parts": {"a": dict(relaxed=False, seed=[3.0, 0.6, -2.15], intervals=54, steps=steps),
                        "b": dict(relaxed=True, seed=[3.0, 0.6, -2.15], intervals=54, steps=relaxed)}}
    found = exact_at_failed(report, table)
    assert list(found) == [(3.0, 0.7, -2.15)]
    assert found[(3.0, 0.7, -2.15)][0]["intervals"] == 81 and found[(3.0, 0.7, -2.15)][0]["chain"] == "a"


def test_markdown_states_a_relaxed_gaits_damper_works():
    judged = dict(status="solved", transcription_error=1e-6, intervals=54, controls=dict(dK1=-0.05, dTo=-0.2),
                  max_floquet=3.0, reason="", exact=dict(totals=dict(stance_knee_damper=0.0123, torso_damper=0.004,
                                                                     swing_knee_damper=-0.01),
                                                         collision=-0.3, climb=-0.2))
    tight = [dict(fraction=0.5, bounds={"dK1": [-0.025, 10], "dTo": [-0.1, 50]}, ipopt_status="Solve_Succeeded",
                  judge=judged), dict(fraction=0.0, bounds={"dK1": [0.0, 10], "dTo": [0.0, 50]},
                                      ipopt_status="Infeasible_Problem_Detected")]
    row = dict(_row((3.0, 0.7, -4.3), "solved"), judge=judged, dampers=dict(stance_knee_damper=0.012, torso_damper=0.004),
               tighten=tight)
    text = markdown({"parts": {"r": dict(key="r", knee_sequence="strike-release", seed=[4, 0.7, -4.3], relaxed=True,
                                         bounds={"dK1": [-10, 10]}, intervals=54, finished=True, loadavg=[1.0],
                                         steps=[row])}})
    assert "dK1 -0.05" in text and "stance-knee damper +0.0123" in text and "dK1 -10..10" in text
    assert "bounds dK1 >= -0.025, dTo >= -0.1: solved" in text
    assert "bounds dK1 >= 0, dTo >= 0: Infeasible_Problem_Detected" in text


def test_raised_end_names_the_last_exact_bound_and_what_the_next_raise_gave():
    from bench.gaits_chain_report import raised_end
    exact = dict(status="solved", exact=dict(totals=dict(torso_damper=0.082, stance_knee_damper=-0.185)))
    path = [dict(fraction=0.75, bounds={"dK1": [-0.002, 10], "dTo": [-0.411, 50]}, ipopt_status="Solve_Succeeded",
                 judge=exact),
            dict(fraction=0.5, bounds={"dK1": [-0.0015, 10], "dTo": [-0.274, 50]},
                 ipopt_status="Infeasible_Problem_Detected")]
    assert raised_end(path) == ("exact down to dTo >= -0.411, dK1 >= -0.002 (torso damper +0.082, stance knee -0.185 "
                                "J/kg); dTo >= -0.274: Infeasible_Problem_Detected")
    path[0]["bounds"] = {"dK1": [-0.0, 10], "dTo": [-0.0, 50]}
    assert raised_end(path[:1]).startswith("exact down to dTo >= 0, dK1 >= 0 ")
