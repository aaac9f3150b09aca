"""``bench.gaits_failures_order``'s replay of the ladder sources' order: a row's ladders keep
their outcomes and seconds, are taken speed, step, both, slope, and a solved row stops at
the ladder that solved it (so no solved row is lost and an unsolved one costs the same)."""

from __future__ import annotations

from bench.gaits_failures_order import attempts, direction, reordered


def test_direction_names_the_axes_a_source_changes():
    assert direction((5.0, 0.9, -4.3), (5.0, 0.9, -2.15)) == "slope"
    assert direction((5.0, 0.9, -4.3), (4.5, 0.8, -4.3)) == "speed+step"


def test_the_order_stops_a_solved_row_at_its_winner_and_keeps_an_unsolved_row_s_cost():
    solved = [("slope", 300.0, False), ("step", 100.0, False), ("speed", 20.0, True)]
    assert reordered(solved) == 20.0                      # the speed ladder first: it solves the row
    assert reordered([("slope", 300.0, False), ("speed", 50.0, False)]) == 350.0
    assert reordered([("speed", 40.0, False), ("slope", 10.0, True)]) == 50.0


def test_attempts_pair_each_ladder_with_its_source_note():
    ladder = ("strike-release ladder from (5 km/h, 0.9 m, -2.15 deg) in 1 rungs: (5 km/h, 0.9 m, -4.3 deg) IPOPT "
              "Maximum_Iterations_Exceeded, 120 iterations, 30.0 s: stopped after 1 solves")
    row = {"speed_kmh": "5.0", "step_length_m": "0.9", "slope_deg": "-4.3", "status": "failed",
           "evidence": f"{ladder} || ladder retry stage from (5, 0.9, -2.15), 1.5 weighted grid steps, attempt 1 of 1"}
    assert attempts(row) == [("slope", 30.0, False)]
