"""The single-gait CLI does not rerun, at a point of a committed table, the knee sequences
the table's preference-ordered search ('thesis') found failing there before its winner
(``problems.gaits.cyclic.table_failures``): e.g. strike-release at +4.3 deg, infeasible."""

from __future__ import annotations

import csv

from problems.gaits.cyclic import table_failures
from problems.gaits.request import GaitRequest

FIELDS = ("speed_kmh", "step_length_m", "slope_deg", "status", "knee_sequence", "candidates",
          "knee_sequence_setting", "method", "intervals")
ROWS = [
    (5.0, 0.7, 4.3, "solved", "bent-contact", "strike-release:failed:0.277 bent-contact:solved:0.2", "thesis", "radau5", 54),
    (5.0, 0.7, 2.15, "solved", "strike-release", "strike-release:solved:0.1 bent-contact:not-tried", "thesis", "radau5", 54),
    (4.5, 0.7, 4.3, "failed", "strike-release", "strike-release:failed:0.29 bent-contact:failed:0.4", "thesis", "radau5", 54),
]


def _table(tmp_path):
    path = tmp_path / "table.csv"
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(FIELDS)
        writer.writerows(ROWS)
    return path


def _request(speed, slope, sequence="thesis", nodes=54):
    return GaitRequest(model="kneed", speed_kmh=speed, step_length=0.7, slope_deg=slope, knee_sequence=sequence,
                       method="radau5", nodes=nodes)


def test_sequences_failed_before_the_tables_winner_are_skipped(tmp_path):
    table = _table(tmp_path)
    assert list(table_failures(table, _request(5.0, 4.3))) == ["strike-release"]


def test_nothing_is_skipped_elsewhere(tmp_path):
    table = _table(tmp_path)
    assert table_failures(table, _request(5.0, 2.15)) == {}       # the first sequence won there
    assert table_failures(table, _request(4.5, 4.3)) == {}        # the row failed: everything is retried
    assert table_failures(table, _request(5.0, 3.2)) == {}        # not a table point
    assert table_failures(table, _request(5.0, 4.3, "auto")) == {}            # cheapest wins: all are searched
    assert table_failures(table, _request(5.0, 4.3, nodes=36)) == {}          # another mesh
