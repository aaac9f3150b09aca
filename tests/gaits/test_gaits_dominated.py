"""The single-gait CLI defers, at a point of committed tables, a knee sequence whose table
optimum there costs more than DOMINATED_RATIO times another candidate's (main command
--slope 4.3: strike-release 0.4066 against free's 0.0609), and runs it only when no gait
of its own run is cheaper than that cost over the ratio (``problems.gaits.dominated``,
``problems.gaits.cyclic._targeted``). Synthetic tables and a stand-in search: no solve."""

from __future__ import annotations

import csv
from types import SimpleNamespace

from problems.gaits import cyclic
from problems.gaits.dominated import DOMINATED_RATIO, dominated, table_costs
from problems.gaits.request import GaitRequest

FIELDS = ("speed_kmh", "step_length_m", "slope_deg", "status", "knee_sequence", "candidates", "method", "intervals")


def _table(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(FIELDS)
        writer.writerows(rows)
    return path


def _tables(tmp_path, free_cost=0.0609, release_cost=0.4066):
    kw = _table(tmp_path / "kneed" / "table.csv", [
        (5.0, 0.7, 4.3, "solved", "strike-release", f"strike-release:solved:{release_cost} bent-contact:not-tried",
         "radau5", 54),
        (5.0, 0.7, 2.15, "solved", "strike-release", "strike-release:solved:0.2 bent-contact:not-tried", "radau5", 54)])
    free = _table(tmp_path / "kneed_free" / "table.csv", [
        (5.0, 0.7, 4.3, "solved", "free", f"free:solved:{free_cost}", "radau5", 54),
        (5.0, 0.7, 2.15, "failed", "free", "free:failed:0.01", "radau5", 54)])
    return [kw, free]


def _request(slope=4.3, sequence="auto", nodes=54, speed=5.0):
    return GaitRequest(model="kneed", speed_kmh=speed, step_length=0.7, slope_deg=slope, knee_sequence=sequence,
                       method="radau5", nodes=nodes)


def test_the_costlier_table_optimum_is_deferred(tmp_path):
    tables = _tables(tmp_path)
    assert table_costs(tables[0], _request()) == {"strike-release": 0.4066}
    found = dominated(tables, _request(), ["free", "strike-release"])
    assert list(found) == ["strike-release"] and found["strike-release"][0] == 0.4066
    assert "0.4066" in found["strike-release"][1] and "free's 0.0609" in found["strike-release"][1]


def test_nothing_is_deferred_without_a_clear_rival(tmp_path):
    tables = _tables(tmp_path)
    assert dominated(tables, _request(sequence="thesis"), ["strike-release", "bent-contact"]) == {}  # order decides
    assert dominated(tables, _request(nodes=36), ["free", "strike-release"]) == {}      # another mesh
    assert dominated(tables, _request(speed=4.5), ["free", "strike-release"]) == {}     # not a table point
    assert dominated(tables, _request(slope=2.15), ["free", "strike-release"]) == {}    # free failed there
    assert dominated(tables, _request(), ["strike-release"]) == {}                      # the rival is not a candidate
    close = _tables(tmp_path / "close", free_cost=0.3, release_cost=0.3 * DOMINATED_RATIO * 0.99)
    assert dominated(close, _request(), ["free", "strike-release"]) == {}               # within the ratio


def _stand_in(costs):
    """A search that returns a gait of the given cost per knee sequence (None: failed)."""
    calls = []

    def find(candidate, *args):
        calls.append(candidate.knee_sequence)
        cost = costs[candidate.knee_sequence]
        return SimpleNamespace(request=candidate, status="failed" if cost is None else "solved",
                               solution=SimpleNamespace(cost=cost))
    return find, calls


def _targeted(monkeypatch, costs):
    find, calls = _stand_in(costs)
    monkeypatch.setattr(cyclic, "_find", find)
    free, release = (_request(sequence=s) for s in ("free", "strike-release"))
    warm = ({"free": "a", "strike-release": "b"}, {"free": (None, free), "strike-release": (None, release)})
    gaits, labels = cyclic._targeted(_request(), [free], warm, 1, lambda g: None, later=[(release, 0.4066)])
    return [g.request.knee_sequence for g in gaits], calls


def test_a_deferred_sequence_is_not_run_when_a_cheaper_gait_is_solved(monkeypatch):
    assert _targeted(monkeypatch, {"free": 0.0609, "strike-release": 0.4})[1] == ["free"]


def test_a_deferred_sequence_runs_when_the_rival_fails_or_costs_more(monkeypatch):
    assert _targeted(monkeypatch, {"free": None, "strike-release": 0.4})[1] == ["free", "strike-release"]
    assert _targeted(monkeypatch, {"free": 0.3, "strike-release": 0.4})[1] == ["free", "strike-release"]
