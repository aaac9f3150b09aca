"""bench.gaits_reach_table: a chain's exact gaits are listed only at rows the table has
failed (not the seed, not solved rows, not steps the judge and the refinement both fail)."""

import numpy as np

from bench.gaits_reach_table import exact_at_failed


def _row(speed, judged, refined=None, seed=False):
    row = dict(speed_kmh=speed, cost=0.3, judge=dict(status=judged, transcription_error=1e-7 if judged == "solved" else 8.0))
    if refined:
        row["refined"] = dict(status=refined, intervals=183, transcription_error=4e-8, cost=0.31)
    return dict(row, seed=True) if seed else row


def test_exact_gaits_at_failed_rows_only():
    table = {"speed_kmh": np.array([4.0, 4.5, 5.0, 5.5]), "step_length_m": np.array([0.9] * 4),
             "slope_deg": np.array([4.3] * 4), "status": np.array(["failed", "failed", "solved", "failed"])}
    part = dict(slope_deg=4.3, step_length_m=0.9, seed_kmh=4.0, intervals=81,
                steps=[_row(4.0, "solved", seed=True), _row(4.5, "failed", refined="solved"), _row(5.0, "solved"),
                       _row(5.5, "failed", refined="failed")])
    found = exact_at_failed({"parts": {"0.9 refine<inf": part}}, table)
    assert list(found) == [(4.5, 0.9, 4.3)]
    (gait,) = found[(4.5, 0.9, 4.3)]
    assert gait["intervals"] == 183 and gait["seed"] == (4.0, 0.9, 4.3) and gait["chain"] == "0.9 refine<inf"
