"""Issue 16 item 3: ``bench.gaits_failures_rules`` parses the ladders a table row's
evidence records and replays the early-stop rules on them (synthetic rows: no solve)."""

from __future__ import annotations

from bench.gaits_failures_rules import as_committed, halvings, ladders, no_identical_repeat, repeats, rung_cap

SOLVED = ("strike-release ladder from (4 km/h, 0.8 m, 2.15 deg) in 2 rungs: (3.75 km/h, 0.8 m, 2.15 deg) IPOPT "
          "Solve_Succeeded, 59 iterations, 12.9 s; (3.5 km/h, 0.8 m, 2.15 deg) IPOPT Maximum_Iterations_Exceeded, "
          "120 iterations, 26.4 s; (3.625 km/h, 0.8 m, 2.15 deg) IPOPT Solve_Succeeded, 90 iterations, 9.6 s; "
          "(3.5 km/h, 0.8 m, 2.15 deg) IPOPT Solve_Succeeded, 45 iterations, 12.6 s; transcription error 4.5e-07 on "
          "54 intervals, not refined, judged on 54 intervals: solved, cost 0.09738, IPOPT Solve_Succeeded")
FAILED = ("strike-release ladder from (3.5 km/h, 0.7 m, 2.15 deg) in 2 rungs: (3.5 km/h, 0.75 m, 2.15 deg) IPOPT "
          "Solve_Succeeded, 43 iterations, 17.7 s; (3.5 km/h, 0.8 m, 2.15 deg) IPOPT Solved_To_Acceptable_Level, 62 "
          "iterations, 23.6 s; transcription error 5.1 on 54 intervals, not refined, judged on 54 intervals: failed "
          "(transcription re-simulates with error 5.13e+00 > 1e-04), cost 0.1035, IPOPT Solved_To_Acceptable_Level | "
          "then bent-contact, converted from it at (3.5 km/h, 0.8 m, 2.15 deg): bent-contact ladder from (3.5 km/h, "
          "0.8 m, 2.15 deg) in 1 rungs: (3.5 km/h, 0.8 m, 2.15 deg) IPOPT Maximum_Iterations_Exceeded, 120 "
          "iterations, 22.5 s; (3.5 km/h, 0.8 m, 2.15 deg) IPOPT Maximum_Iterations_Exceeded, 120 iterations, 17.7 s: "
          "stopped after 2 solves")
ROW = {"speed_kmh": "3.5", "step_length_m": "0.8", "slope_deg": "2.15", "status": "solved",
       "evidence": f"{SOLVED} || ladder retry stage from (4, 0.8, 2.15) || earlier attempt: {FAILED}"}


def test_ladders_and_rules_replay_the_recorded_solves():
    first, second, third = ladders([ROW])
    assert (first.end, second.end, third.end) == ("solved", "judged-failed", "stopped")
    assert first.latest and not second.latest and third.continuation and not second.continuation
    assert len(first.solves) == 4 and len(third.solves) == 2 and len(repeats(third)) == 1
    assert as_committed(third) == (22.5 + 17.7, True)
    assert no_identical_repeat(third)[0] == 22.5 and no_identical_repeat(first) == as_committed(first)
    assert halvings(0)(first) == (12.9 + 26.4, False) and halvings(1)(first) == as_committed(first)
    seconds, kept = rung_cap(80)(first)
    assert not kept and abs(seconds - (12.9 + 26.4 * 80 / 120 + 9.6 * 80 / 90 + 12.6)) < 1e-9


def test_the_continuation_rule_skips_uphill_and_converged_points_only():
    from problems.gaits.table_rules import skip_continuation

    level, up = {"slope_deg": 0.0}, {"slope_deg": 4.3}
    assert skip_continuation(level, False) is None and skip_continuation({"slope_deg": -4.3}, False) is None
    assert skip_continuation(up, False).startswith("uphill") and "converged" in skip_continuation(level, True)
    assert skip_continuation(up, False, "always") is None and skip_continuation(level, True, "always") is None
    first, second, third = ladders([ROW])
    assert third.after == "judged-failed" and first.after == second.after == ""
    from bench.gaits_failures_rules import continuation_rule, stage_rules
    assert continuation_rule(third) == (0.0, True) and stage_rules(third) == (0.0, True)      # uphill, skipped
    assert stage_rules(first) == as_committed(first) and continuation_rule(second) == as_committed(second)


def test_the_ladder_stage_applies_the_continuation_rule(monkeypatch):
    """Stand-in ladders that stop short of their point: at an uphill point the stage stops
    after strike-release and says why; with ``always``, and on level ground, it goes on in
    bent-contact."""
    import numpy as np

    from problems.gaits import table_ladder
    from problems.gaits.table_points import TableConfig

    calls, halts = [], []

    def attempt(config, start, sequence, w, duals, point, note, halve, refine_below, levels):
        calls.append(sequence)
        assert refine_below == table_ladder.REFINE_BELOW
        halts.append(halve("Infeasible_Problem_Detected") is not None and halve("Maximum_Iterations_Exceeded") is None)
        return None, f"{sequence} ladder from somewhere: stopped after 1 solves", dict(start), w

    level = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}
    monkeypatch.setattr(table_ladder, "source_optimum",
                        lambda config, payload: (dict(level), "strike-release", np.zeros(3), None))
    monkeypatch.setattr(table_ladder, "attempt", attempt)
    monkeypatch.setattr(table_ladder, "converted", lambda config, at, sequence, w, other: w)
    config, up = TableConfig("kneed", "radau5", 54, "thesis"), {**level, "slope_deg": 4.3}
    row, payload = table_ladder.solve_ladder(config, "v", 1.0, up, np.zeros(3))
    assert calls == ["strike-release"] and payload is None and row["status"] == "failed"
    assert "; bent-contact not tried: uphill" in row["evidence"]
    assert row["candidates"] == "strike-release:failed bent-contact:not-tried"
    assert halts == [True]                      # no continuation follows: no halving after an infeasible rung
    for point, mode, halted in ((up, "always", [False, False]), (level, "rule", [False, True])):
        calls.clear(), halts.clear()
        row, _ = table_ladder.solve_ladder(config, "v", 1.0, point, np.zeros(3), continuation=mode)
        assert calls == ["strike-release", "bent-contact"] and "not tried" not in row["evidence"]
        assert halts == halted                  # the continuation (the last ladder) halts, with 'rule'


def test_no_halving_after_a_final_status_in_a_ladder_no_continuation_follows(monkeypatch):
    """``table_rules.stop_halving`` in ``climb``: a stand-in solver that fails every rung
    with ``status``; the ladder halves (2 more solves) unless the rule stops it at once, and
    then the rung's line says why."""
    from types import SimpleNamespace

    import numpy as np

    from problems.gaits import table_ladder
    from problems.gaits.table_points import TableConfig
    from problems.gaits.table_rules import FINAL_STATUSES, stop_halving

    status = []

    class Solver:
        def solve(self, w, parameters, cap, duals, max_restorations=None):
            return SimpleNamespace(success=False, status=status[0], iterations=7, w=w)

    monkeypatch.setattr(table_ladder, "cached_solver", lambda request, intervals, options: (options, Solver()))
    monkeypatch.setattr(table_ladder, "dict_request", lambda config, point, sequence: SimpleNamespace(intervals=54))
    monkeypatch.setattr(table_ladder, "nlp_parameters", lambda request: None)      # no model built: 0.5 s each
    level = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}
    config, goal = TableConfig("kneed", "radau5", 54, "thesis"), {**level, "speed_kmh": 5.25}
    for name, last, mode, solves in (("Restoration_Phases_Exceeded", True, "rule", 1),
                                     ("Restoration_Phases_Exceeded", False, "rule", 3),
                                     ("Restoration_Phases_Exceeded", True, "always", 3),
                                     ("Maximum_Iterations_Exceeded", True, "rule", 3)):
        status[:] = [name]
        solution, lines, at, _ = table_ladder.climb(config, level, "strike-release", np.zeros(3), None, goal,
                                                    halve=lambda s: stop_halving(s, last, mode))
        assert solution is None and at == level and len(lines) == solves, (name, last, mode)
        assert ("no halving after" in lines[-1]) == (solves == 1)
    assert set(FINAL_STATUSES) == {"Restoration_Phases_Exceeded", "Infeasible_Problem_Detected", "Maximum_CpuTime_Exceeded"}


def test_a_rung_is_capped_in_cpu_time_above_every_converged_rung_on_record(monkeypatch):
    """Each rung's warm solve gets IPOPT's ``max_cpu_time`` = ``RUNG_MAX_CPU_S`` (CPU
    seconds: independent of the machine's load), and every converged rung the committed KW
    table records took less wall time (so less CPU time) than that cap."""
    import csv
    from pathlib import Path
    from types import SimpleNamespace

    import numpy as np

    from problems.gaits import table_ladder
    from problems.gaits.table_points import TableConfig

    seen = []

    class Solver:
        def solve(self, w, parameters, cap, duals, max_restorations=None):
            return SimpleNamespace(success=True, status="Solve_Succeeded", iterations=3, w=w, lam_g=np.zeros(0),
                                   lam_x=np.zeros(0))

    monkeypatch.setattr(table_ladder, "cached_solver", lambda request, intervals, options: (seen.append(options), Solver()))
    level = {"speed_kmh": 5.0, "step_length_m": 0.7, "slope_deg": 0.0}
    table_ladder.climb(TableConfig("kneed", "radau5", 54, "thesis"), level, "strike-release", np.zeros(3), None,
                       {**level, "speed_kmh": 5.25})
    assert seen and all(o.extra["max_cpu_time"] == table_ladder.RUNG_MAX_CPU_S and o.max_iter == table_ladder.RUNG_MAX_ITER
                        for o in seen)
    table = Path(__file__).resolve().parents[2] / "results/gaits/kneed/table.csv"
    with open(table, newline="", encoding="utf-8") as fh:
        converged = [s.seconds for lad in ladders(list(csv.DictReader(fh))) for s in lad.solves if s.converged]
    assert len(converged) > 100 and max(converged) < table_ladder.RUNG_MAX_CPU_S


def test_the_ladder_chooser_keeps_to_the_given_points_and_sources():
    from ocp.grid import Grid
    from problems.gaits.table_ladder_pick import LadderRetry

    grid = Grid.of(speed_kmh=[3.0, 3.5, 4.0, 4.5], step_length_m=[0.7], slope_deg=[4.3])
    rows = {(0, 0, 0): {"status": "solved"}, (1, 0, 0): {"status": "solved"}, (2, 0, 0): {"status": "failed"},
            (3, 0, 0): {"status": "failed"}}
    chooser = LadderRetry(grid, rows, 3, only={(3, 0, 0)}, sources={(0, 0, 0)})
    pick = chooser(grid, {(0, 0, 0), (1, 0, 0)}, {}, set(), (0, 0, 0), 1800.0)
    assert (pick.index, pick.source) == ((3, 0, 0), (0, 0, 0))            # not (2, 0, 0), not the nearer (1, 0, 0)
    assert chooser(grid, {(0, 0, 0), (1, 0, 0)}, {}, set(), (0, 0, 0), 1800.0) is None


def test_the_bench_replays_the_cpu_cap_and_the_final_status_rule():
    """Replayed on a synthetic stopped ladder: each solve at most ``RUNG_MAX_CPU_S``; after a
    rung that ended ``Restoration_Phases_Exceeded`` the solves are dropped where no
    continuation follows (uphill), kept on level ground (a continuation may follow)."""
    from bench.gaits_failures_rules import stage_rules_cap, stage_rules_final
    from problems.gaits.table_ladder import RUNG_MAX_CPU_S

    text = ("strike-release ladder from (5 km/h, 0.7 m, {0} deg) in 2 rungs: (5.25 km/h, 0.7 m, {0} deg) IPOPT "
            "Restoration_Phases_Exceeded, 80 iterations, 200.0 s; (5.125 km/h, 0.7 m, {0} deg) IPOPT Solve_Succeeded, "
            "20 iterations, 4.0 s; (5.25 km/h, 0.7 m, {0} deg) IPOPT Maximum_Iterations_Exceeded, 120 iterations, "
            "30.0 s: stopped after 3 solves")
    up, level = (ladders([{"speed_kmh": "5.5", "step_length_m": "0.7", "slope_deg": s, "evidence": text.format(s)}])[0]
                 for s in ("4.3", "0"))
    assert stage_rules_cap(up) == stage_rules_cap(level) == (RUNG_MAX_CPU_S + 4.0 + 30.0, True)
    assert stage_rules_final(up) == (RUNG_MAX_CPU_S, True) and stage_rules_final(level) == stage_rules_cap(level)
