"""Sweep engine: grid, continuation order, resumable store, in-process / process / Dask runs.

The solve is Newton's method for x**3 = a*b: cheap, and its iteration count drops with a
good warm start, so continuation is visible in the results. Calls are logged to a file
(one JSON line per call, appended), which counts them across worker processes too.
"""

from __future__ import annotations

import collections
import csv
import functools
import json
import math
import os
import sys
import types
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

from ocp.grid import Grid, continuation_order
from ocp.sweep import run_sweep
from ocp.sweep_store import SweepStore, parse_index

FIELDS = ("status", "x", "iterations", "x0")


def cube_root(point, warm, *, log=None, fail_at=(), raise_at=(), interrupt_at=None):
    """Newton for x**3 = a*b from ``warm[0]`` (else 1); top-level, so partials pickle."""
    key = (point["a"], point["b"])
    if log is not None:
        calls = Path(log).read_text().count("\n") if Path(log).exists() else 0
        with open(log, "a") as fh:
            fh.write(json.dumps([*key, os.getpid()]) + "\n")
        if interrupt_at is not None and calls + 1 == interrupt_at:
            raise KeyboardInterrupt
    if key in raise_at:
        raise ValueError("no root here\nsecond line of the message")
    target = point["a"] * point["b"]
    x0 = 1.0 if warm is None else float(warm[0])
    x, n = x0, 0
    while abs(x**3 - target) > 1e-12 * target:
        x -= (x**3 - target) / (3 * x**2)
        n += 1
    row = {"status": "ok", "x": x, "iterations": n, "x0": x0}
    if key in fail_at:
        return {**row, "status": "diverged"}, None
    return row, np.array([x, target])


def small_grid():
    return Grid.of(a=np.linspace(2.0, 20.0, 5), b=np.linspace(3.0, 30.0, 6))


def calls(log):
    path = Path(log)
    return [tuple(json.loads(line)[:2]) for line in path.read_text().splitlines()] if path.exists() else []


def caller_pids(log):
    return [json.loads(line)[2] for line in Path(log).read_text().splitlines()]


def csv_rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def point_counts(path):
    return collections.Counter((float(r["a"]), float(r["b"])) for r in csv_rows(path))


# -- Grid --------------------------------------------------------------------------------

def test_grid_validation():
    with pytest.raises(ValueError, match="at least one axis"):
        Grid(())
    with pytest.raises(ValueError, match="no values"):
        Grid((("a", ()),))
    with pytest.raises(ValueError, match="unique"):
        Grid((("a", (1.0,)), ("a", (2.0,))))
    with pytest.raises(ValueError, match="non-finite"):
        Grid.of(a=[1.0, math.nan])
    with pytest.raises(ValueError, match="non-finite"):
        Grid.of(a=[1.0, math.inf])
    with pytest.raises(ValueError, match="monotonic"):
        Grid.of(a=[1.0, 3.0, 2.0])
    with pytest.raises(ValueError, match="monotonic"):
        Grid.of(a=[1.0, 1.0])
    with pytest.raises(ValueError, match="non-empty"):
        Grid((("", (1.0,)),))
    assert Grid.of(a=[3, 2, 1]).axes == (("a", (3.0, 2.0, 1.0)),)   # decreasing is fine


def test_grid_points_index_neighbours():
    grid = Grid.of(speed=[0.8, 1.0, 1.2], step=[0.5, 0.6], slope=[-0.1, 0.0, 0.1, 0.2])
    assert grid.shape == (3, 2, 4) and grid.size == 24 and grid.names == ("speed", "step", "slope")
    points = grid.points()
    assert points[0] == {"speed": 0.8, "step": 0.5, "slope": -0.1}
    assert points[1] == {"speed": 0.8, "step": 0.5, "slope": 0.0}         # last axis fastest
    assert [grid.index(p) for p in points] == grid.indices()
    assert grid.points() == points                                        # deterministic
    assert grid.index({"speed": 0.1 + 0.2 + 0.7, "step": 0.6, "slope": 0.1, "other": 5}) == (1, 1, 2)
    with pytest.raises(ValueError, match="not on the grid"):
        grid.index({"speed": 0.9, "step": 0.6, "slope": 0.1})
    with pytest.raises(ValueError, match="no value"):
        grid.index({"speed": 0.8, "step": 0.6})
    with pytest.raises(ValueError, match="not in a grid"):
        grid.neighbours((3, 0, 0))
    assert grid.neighbours((0, 0, 0)) == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    assert sorted(grid.neighbours((1, 1, 2))) == sorted([(0, 1, 2), (2, 1, 2), (1, 0, 2), (1, 1, 1), (1, 1, 3)])
    for idx in grid.indices():
        for nb in grid.neighbours(idx):
            assert sum(abs(i - j) for i, j in zip(idx, nb)) == 1
    assert grid.centre() == (1, 1, 2)


# -- continuation order ------------------------------------------------------------------

@pytest.mark.parametrize("shape", [(11, 15), (9, 6, 5), (1,), (2, 1, 3), (4,)])
@pytest.mark.parametrize("corner_seed", [False, True])
def test_continuation_order_covers_grid_from_neighbours(shape, corner_seed):
    grid = Grid(tuple((f"p{k}", tuple(float(v) for v in range(n))) for k, n in enumerate(shape)))
    seed = tuple(n - 1 for n in shape) if corner_seed else None
    order = continuation_order(grid, seed)
    indices = [idx for idx, _ in order]
    assert sorted(indices) == sorted(grid.indices())                     # every point once
    assert order[0] == ((seed or grid.centre()), None)
    position = {idx: k for k, idx in enumerate(indices)}
    for k, (idx, parent) in enumerate(order[1:], start=1):
        assert parent is not None and position[parent] < k
        assert sum(abs(i - j) for i, j in zip(idx, parent)) == 1         # Manhattan neighbour
    # breadth-first: distance from the seed never decreases along the order
    start = order[0][0]
    dist = [sum(abs(i - j) for i, j in zip(idx, start)) for idx in indices]
    assert dist == sorted(dist)


# -- running -----------------------------------------------------------------------------

def test_serial_sweep_warm_starts_from_parent(tmp_path):
    grid = small_grid()
    store = SweepStore(tmp_path / "t.csv", grid, FIELDS)
    log = tmp_path / "calls.log"
    summary = run_sweep(grid, functools.partial(cube_root, log=str(log)), store, workers=1, progress=False)
    assert (summary.total, summary.skipped, summary.solved, summary.failed) == (30, 0, 30, 0)
    assert summary.points_per_second > 0
    assert len(calls(log)) == 30
    counts = point_counts(store.path)
    assert set(counts) == {(p["a"], p["b"]) for p in grid.points()} and set(counts.values()) == {1}

    rows = {grid.index({"a": float(r["a"]), "b": float(r["b"])}): r for r in csv_rows(store.path)}
    warm_total = cold_total = 0
    for idx, parent in continuation_order(grid):
        row = rows[idx]
        assert row["status"] == "ok"
        assert parse_index(row["warm_from"]) == parent
        cold = cube_root(grid.point(idx), None)[0]["iterations"]
        if parent is None:
            assert float(row["x0"]) == 1.0
        else:
            assert float(row["x0"]) == float(rows[parent]["x"])          # the parent's solution
            assert int(row["iterations"]) <= cold
        warm_total += int(row["iterations"])
        cold_total += cold
        assert abs(float(row["x"]) ** 3 / (grid.point(idx)["a"] * grid.point(idx)["b"]) - 1) < 1e-11
    assert warm_total < 0.6 * cold_total
    assert np.array_equal(store.payload((0, 0)), [float(rows[(0, 0)]["x"]), 6.0])


def test_failed_and_raising_points_are_kept_and_not_recomputed(tmp_path):
    grid = small_grid()
    order = continuation_order(grid)
    failing, raising = order[1][0], order[3][0]          # both have children in the order
    fail_at = (tuple(grid.point(failing).values()),)
    raise_at = (tuple(grid.point(raising).values()),)
    log = tmp_path / "calls.log"
    solve = functools.partial(cube_root, log=str(log), fail_at=fail_at, raise_at=raise_at)
    store = SweepStore(tmp_path / "t.csv", grid, FIELDS)
    summary = run_sweep(grid, solve, store, workers=1, progress=False)
    assert (summary.solved, summary.failed) == (28, 2)

    rows = store.rows()
    assert rows[failing]["status"] == "diverged" and not store.has_payload(failing)
    status = rows[raising]["status"]
    assert status == "error: ValueError: no root here second line of the message"
    assert rows[raising]["x"] == "" and not store.has_payload(raising)
    # children of a failed parent take another successful finished neighbour, or none
    for idx, parent in order:
        source = parse_index(rows[idx]["warm_from"])
        if parent in (failing, raising):
            assert source != parent
            assert source is None or (source in grid.neighbours(idx) and store.has_payload(source))
        elif parent is not None:
            assert source == parent

    again = run_sweep(grid, solve, SweepStore(tmp_path / "t.csv", grid, FIELDS), workers=1, progress=False)
    assert (again.skipped, again.computed) == (30, 0)
    assert len(calls(log)) == 30
    reopened = SweepStore(tmp_path / "t.csv", grid, FIELDS).rows()
    assert reopened[failing]["status"] == "diverged" and reopened[raising]["status"] == status
    assert set(point_counts(store.path).values()) == {1}


def test_resume_after_interrupt_computes_only_missing_points(tmp_path):
    grid = small_grid()
    path = tmp_path / "t.csv"
    first_log, second_log = tmp_path / "first.log", tmp_path / "second.log"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(grid, functools.partial(cube_root, log=str(first_log), interrupt_at=8),
                  SweepStore(path, grid, FIELDS), workers=1, progress=False)
    stored = SweepStore(path, grid, FIELDS).done()
    assert len(stored) == 7 and len(csv_rows(path)) == 7
    assert stored == {idx for idx, _ in continuation_order(grid)[:7]}

    store = SweepStore(path, grid, FIELDS)
    summary = run_sweep(grid, functools.partial(cube_root, log=str(second_log)), store, workers=1, progress=False)
    assert (summary.skipped, summary.solved) == (7, 23)
    recomputed = {grid.index(dict(zip(("a", "b"), key))) for key in calls(second_log)}
    assert len(calls(second_log)) == 23 and recomputed == set(grid.indices()) - stored
    counts = point_counts(path)
    assert len(counts) == 30 and set(counts.values()) == {1}
    # the first resumed point is warm-started from a payload stored by the first run
    first_resumed = continuation_order(grid)[7]
    rows = store.rows()
    assert parse_index(rows[first_resumed[0]]["warm_from"]) == first_resumed[1]
    assert float(rows[first_resumed[0]]["x0"]) == float(rows[first_resumed[1]]["x"])


def test_truncated_last_line_is_tolerated(tmp_path):
    grid = small_grid()
    path = tmp_path / "t.csv"
    run_sweep(grid, cube_root, SweepStore(path, grid, FIELDS), workers=1, progress=False)
    data = path.read_bytes()
    path.write_bytes(data[:-7])                          # crash in the middle of the last row
    store = SweepStore(path, grid, FIELDS)
    assert len(store.done()) == 29
    assert path.read_bytes().endswith(b"\n")             # the partial line was cut off
    log = tmp_path / "calls.log"
    summary = run_sweep(grid, functools.partial(cube_root, log=str(log)), store, workers=1, progress=False)
    assert summary.computed == 1 and len(calls(log)) == 1
    rows = csv_rows(path)
    assert all(None not in r and None not in r.values() for r in rows)   # every row complete
    counts = point_counts(path)
    assert len(counts) == 30 and set(counts.values()) == {1}


def test_truncated_header_and_header_mismatch(tmp_path):
    grid = small_grid()
    path = tmp_path / "t.csv"
    path.write_text("a,b,sta")                           # crash while writing the header
    store = SweepStore(path, grid, FIELDS)
    assert store.done() == frozenset()
    assert path.read_text().splitlines()[0] == "a,b,status,x,iterations,x0,warm_from,seconds"
    with pytest.raises(ValueError, match="header"):
        SweepStore(path, grid, ("status", "x"))
    with pytest.raises(ValueError, match="header"):
        SweepStore(path, Grid.of(a=[1.0], c=[2.0]), FIELDS)
    with pytest.raises(ValueError, match="twice"):
        SweepStore(tmp_path / "u.csv", grid, ("status", "a"))


def test_store_rejects_bad_rows(tmp_path):
    grid = small_grid()
    store = SweepStore(tmp_path / "t.csv", grid, FIELDS)
    with pytest.raises(ValueError, match="not among"):
        store.append((0, 0), {"status": "ok", "cost": 1.0}, None)
    with pytest.raises(ValueError, match="status"):
        store.append((0, 0), {"x": 1.0}, None)
    with pytest.raises(TypeError, match="scalar"):
        store.append((0, 0), {"status": "ok", "x": [1.0, 2.0]}, None)
    store.append((0, 0), {"status": "ok", "x": np.float64(2.5), "iterations": np.int64(3)}, np.zeros(2))
    with pytest.raises(ValueError, match="already"):
        store.append((0, 0), {"status": "ok"}, None)
    row = SweepStore(tmp_path / "t.csv", grid, FIELDS).rows()[(0, 0)]
    assert (row["x"], row["iterations"], row["x0"]) == ("2.5", "3", "")
    with pytest.raises(ValueError, match="different grid"):
        run_sweep(Grid.of(a=[1.0], b=[2.0]), cube_root, store, workers=1, progress=False)


def test_rows_of_other_grids_are_kept_but_ignored(tmp_path):
    path = tmp_path / "t.csv"
    coarse = Grid.of(a=[1.0, 20.0], b=[1.0, 30.0])
    run_sweep(coarse, cube_root, SweepStore(path, coarse, FIELDS), workers=1, progress=False)
    fine = Grid.of(a=[1.0, 10.5, 20.0], b=[1.0, 15.5, 30.0])
    store = SweepStore(path, fine, FIELDS)
    assert store.done() == {(0, 0), (0, 2), (2, 0), (2, 2)}
    assert store.has_payload((2, 2))                     # payloads are keyed by values
    summary = run_sweep(fine, cube_root, store, workers=1, progress=False)
    assert (summary.skipped, summary.computed) == (4, 5)


def test_two_processes_match_one(tmp_path):
    grid = small_grid()
    fail_at = ((grid.axes[0][1][1], grid.axes[1][1][2]),)
    raise_at = ((grid.axes[0][1][4], grid.axes[1][1][0]),)
    serial = SweepStore(tmp_path / "serial.csv", grid, FIELDS)
    parallel = SweepStore(tmp_path / "parallel.csv", grid, FIELDS)
    solve = functools.partial(cube_root, fail_at=fail_at, raise_at=raise_at)
    run_sweep(grid, functools.partial(solve, log=str(tmp_path / "serial.log")), serial, workers=1, progress=False)
    log = tmp_path / "parallel.log"
    summary = run_sweep(grid, functools.partial(solve, log=str(log)), parallel, workers=2, progress=False)
    assert (summary.solved, summary.failed) == (28, 2)
    assert len(calls(log)) == 30 and os.getpid() not in caller_pids(log)   # solved in workers
    assert set(caller_pids(tmp_path / "serial.log")) == {os.getpid()}
    a, b = serial.rows(), parallel.rows()
    assert a.keys() == b.keys() == set(grid.indices())
    for idx in a:
        assert a[idx]["status"] == b[idx]["status"]
        if a[idx]["x"]:
            assert math.isclose(float(a[idx]["x"]), float(b[idx]["x"]), rel_tol=1e-12)
        source = parse_index(b[idx]["warm_from"])
        assert source is None or source in grid.neighbours(idx)
    assert set(point_counts(parallel.path).values()) == {1}


def test_unpicklable_solve_is_refused_for_processes(tmp_path):
    grid = small_grid()
    store = SweepStore(tmp_path / "t.csv", grid, FIELDS)
    with pytest.raises(TypeError, match="picklable"):
        run_sweep(grid, lambda p, w: cube_root(p, w), store, workers=2, progress=False)
    assert store.done() == frozenset()


def test_progress_bar_only_when_asked(tmp_path, capsys):
    grid = small_grid()
    run_sweep(grid, cube_root, SweepStore(tmp_path / "t.csv", grid, FIELDS), workers=1, progress=True)
    err = capsys.readouterr().err
    assert "\r" in err and "30/30" in err and "solved 30" in err and "ETA" in err
    assert err.endswith("\n") and err.count("\n") == 1    # one line, rewritten in place
    run_sweep(grid, cube_root, SweepStore(tmp_path / "u.csv", grid, FIELDS), workers=1, progress=False)
    assert capsys.readouterr().err == ""


def test_dask_missing_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)   # import fails, installed or not
    grid = small_grid()
    with pytest.raises(RuntimeError, match=r'pip install "dask\[distributed\]"'):
        run_sweep(grid, cube_root, SweepStore(tmp_path / "t.csv", grid, FIELDS),
                  scheduler="tcp://127.0.0.1:8786", progress=False)


class _FakeClient:
    """Just the part of dask.distributed.Client the sweep uses; runs tasks at once."""

    instances: list = []

    def __init__(self, address):
        self.address, self.submitted, self.closed = address, 0, False
        _FakeClient.instances.append(self)

    def nthreads(self):
        return {"tcp://w1": 2, "tcp://w2": 1}

    def submit(self, fn, *args, pure=True):
        assert pure is False
        self.submitted += 1
        future = Future()
        future.set_result(fn(*args))
        return future

    def close(self):
        self.closed = True


def _fake_wait(futures, return_when="ALL_COMPLETED"):
    assert return_when == "FIRST_COMPLETED"
    return types.SimpleNamespace(done={f for f in futures if f.done()}, not_done=set())


def test_dask_backend_submission(tmp_path, monkeypatch):
    fake = types.ModuleType("dask.distributed")
    fake.Client, fake.wait = _FakeClient, _fake_wait
    monkeypatch.setitem(sys.modules, "dask", types.ModuleType("dask"))
    monkeypatch.setitem(sys.modules, "dask.distributed", fake)
    monkeypatch.setattr(_FakeClient, "instances", [])
    grid = small_grid()
    store = SweepStore(tmp_path / "t.csv", grid, FIELDS)
    summary = run_sweep(grid, cube_root, store, scheduler="tcp://10.0.0.1:8786", progress=False)
    (client,) = _FakeClient.instances
    assert client.address == "tcp://10.0.0.1:8786" and client.submitted == 30 and client.closed
    assert summary.solved == 30 and len(store.done()) == 30
