"""Issue 16 item 6: a single request inside a committed table's range starts from the
nearest solved point; between points equally far (grid steps), the one on the request's
own slope (problems.gaits.stored.nearest_start). Synthetic two-row tables, no solve."""

from __future__ import annotations

import csv
import types

import numpy as np

from ocp.sweep_store import payload_name
from problems.gaits.request import GaitRequest
from problems.gaits.stored import nearest_start
from problems.gaits.table_points import pack_payload
from problems.gaits.walkers import walker_task


def _table(path, points):
    kw = walker_task("kneed")
    controls = [f"control_{c}" for c in kw.build_model(0.0, {}).control_names]
    (path / "table.warm").mkdir()
    with open(path / "table.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["speed_kmh", "step_length_m", "slope_deg", "status", "candidates", "knee_sequence",
                         "method", "intervals", *controls])
        for k, (v, l, s) in enumerate(points):
            writer.writerow([v, l, s, "solved", "strike-release:solved:0.1", "strike-release", kw.default_method,
                             kw.default_intervals, *[0.1] * len(controls)])
            point = {"speed_kmh": v, "step_length_m": l, "slope_deg": s}
            np.save(path / "table.warm" / payload_name(point),
                    pack_payload(point, [types.SimpleNamespace(w=np.full(3, k + 1.0))]))
    return path / "table.csv"


def test_equally_far_points_prefer_the_requests_slope(tmp_path):
    """4.5 km/h 0.5 m +4.3: one grid step from (4.5, 0.5, +2.15) and from (4, 0.5, +4.3);
    the same-slope point wins whichever comes first in the table; a nearer point on
    another slope still wins."""
    for order in ([(4.5, 0.5, 2.15), (4.0, 0.5, 4.3)], [(4.0, 0.5, 4.3), (4.5, 0.5, 2.15)]):
        (tmp_path / str(order[0][0])).mkdir()
        path = _table(tmp_path / str(order[0][0]), order + [(4.5, 0.6, 0.0)])
        text, starts = nearest_start(path, GaitRequest(speed_kmh=4.5, step_length=0.5, slope_deg=4.3,
                                                       knee_sequence="strike-release"))
        assert starts["strike-release"][1].speed_kmh == 4.0 and starts["strike-release"][1].slope_deg == 4.3
        assert "strike-release from (4, 0.5, 4.3)" in text
    text, starts = nearest_start(path, GaitRequest(speed_kmh=4.5, step_length=0.5, slope_deg=2.5,
                                                   knee_sequence="strike-release"))
    assert starts["strike-release"][1].slope_deg == 2.15     # 0.16 grid steps away beats 1 step along the speed
