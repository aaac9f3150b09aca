"""A real Dask cluster (``distributed.LocalCluster``, 2 worker processes) runs a small gait
table (``python -m problems.gait_table --scheduler``, through ocp.sweep's Dask backend) and
a small batch (``python -m problems.batch --scheduler``); both give what the local run gives."""

from __future__ import annotations

import csv

import pytest

from batch_helpers import TIMING_ATTRS, same_hdf5, status_rows, walk_clips
from problems.batch.cli import main as batch_main

distributed = pytest.importorskip("distributed")

TIMING_COLUMNS = ("solve_s", *TIMING_ATTRS)


@pytest.fixture(scope="module")
def scheduler():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        yield cluster.scheduler_address


def _table(path):
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in csv.DictReader(f)]


@pytest.mark.slow
def test_gait_table_on_a_local_cluster_equals_the_local_run(tmp_path, scheduler):
    from problems.gaits.table import main as table_main

    args = ["--model", "anthropomorphic", "--speeds", "3:4:2", "--step-lengths", "0.6:0.6:1", "--nodes", "30",
            "--no-progress", "--no-report"]
    assert table_main(args + ["--out", str(tmp_path / "local"), "--workers", "1"]) == 0
    assert table_main(args + ["--out", str(tmp_path / "dask"), "--scheduler", scheduler]) == 0
    local, dask = _table(tmp_path / "local" / "table.csv"), _table(tmp_path / "dask" / "table.csv")
    assert len(local) == 2 and all(r["status"] == "solved" for r in local)
    key = lambda r: (r["speed_kmh"], r["step_length_m"])  # noqa: E731
    differences = [(key(a), k, a[k], b[k]) for a, b in zip(sorted(local, key=key), sorted(dask, key=key))
                   for k in a if a[k] != b.get(k)]
    assert len(dask) == len(local) and differences == []


@pytest.mark.slow
def test_batch_on_a_local_cluster_equals_the_local_run(tmp_path, scheduler):
    walk_clips(tmp_path / "clips", 2)
    pattern = str(tmp_path / "clips" / "*.h5")
    assert batch_main(["contact", pattern, "--out", str(tmp_path / "local"), "--workers", "1", "--no-progress",
                       "--", "--quiet"]) == 0
    assert batch_main(["contact", pattern, "--out", str(tmp_path / "dask"), "--scheduler", scheduler,
                       "--no-progress", "--", "--quiet"]) == 0
    strip = lambda rows: sorted(({k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows),  # noqa: E731
                                key=lambda r: r["clip"])
    local, dask = status_rows(tmp_path / "local"), status_rows(tmp_path / "dask")
    assert strip(dask) == strip(local) and len(local) == 2
    for row in local:
        assert same_hdf5(tmp_path / "local" / row["output"], tmp_path / "dask" / row["output"]) == []
