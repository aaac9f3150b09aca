"""The single-gait CLI does not rerun, at a point of a committed table, the knee sequences
the table's search found failing there on the same mesh (``problems.gaits.cyclic.
table_failures``; e.g. strike-release at +4.3 deg, infeasible), and it takes each knee
sequence's start from the walker's tables of every family (``table_paths``)."""

from __future__ import annotations

import argparse
import csv

from problems.gaits.cyclic import REPOSITORY, table_failures, table_paths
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


def test_sequences_the_table_found_failing_at_the_point_are_listed(tmp_path):
    table = _table(tmp_path)
    assert list(table_failures(table, _request(5.0, 4.3))) == ["strike-release"]
    assert list(table_failures(table, _request(5.0, 4.3, "auto"))) == ["strike-release"]
    assert list(table_failures(table, _request(4.5, 4.3))) == ["strike-release", "bent-contact"]


def test_nothing_is_listed_elsewhere(tmp_path):
    table = _table(tmp_path)
    assert table_failures(table, _request(5.0, 2.15)) == {}       # solved there
    assert table_failures(table, _request(5.0, 3.2)) == {}        # not a table point
    assert table_failures(table, _request(5.0, 4.3, nodes=36)) == {}          # another mesh


def test_tables_of_every_family_of_the_walker(tmp_path):
    args = argparse.Namespace(table="default", model="kneed")
    paths = table_paths(args)
    assert paths and paths[0] == REPOSITORY / "results" / "gaits" / "kneed" / "table.csv"
    assert all(p.parent.name.startswith("kneed") for p in paths)
    assert table_paths(argparse.Namespace(table="none", model="kneed")) == []
    assert table_paths(argparse.Namespace(table=str(_table(tmp_path)), model="kneed")) == [tmp_path / "table.csv"]
