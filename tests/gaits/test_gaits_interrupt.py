"""Issue 14 item 4 (gait table): a small table killed mid-run with SIGINT and with SIGKILL,
then resumed. Every point finished before the kill is kept byte for byte and is not
computed again; no half-written row or payload survives; the resumed table is complete.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from ocp.grid import Grid
from ocp.sweep_store import SweepStore
from problems.gaits.table import axis_values, table_settings
from problems.gaits.table_points import TableConfig, table_fields
from problems.gaits.walkers import walker_task

SPEEDS, LENGTHS = "3:5:2", "0.6:0.8:3"
POINTS = 6
"""Six points: a kill after 2 finished rows (3 if two end together) leaves at most 2 in
flight (2 workers), so at least one is left for the resume."""


def command(out, workers: int) -> list[str]:
    return [sys.executable, "-m", "problems.gait_table", "--model", "anthropomorphic", "--speeds", SPEEDS,
            "--step-lengths", LENGTHS, "--nodes", "20", "--workers", str(workers), "--no-progress",
            "--no-report", "--out", str(out)]


def data_lines(path) -> list[bytes]:
    return path.read_bytes().splitlines(keepends=True)[1:] if path.exists() else []


def run_until_rows_then(out, workers: int, sig: int, rows: int = 2):
    """Start the table in its own session, wait for ``rows`` finished points, send ``sig``
    to the whole process group (as a terminal's Ctrl-C does), wait for the end."""
    proc = subprocess.Popen(command(out, workers), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 240
    while len([b for b in data_lines(out / "table.csv") if b.endswith(b"\n")]) < rows:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the table did not get going"
        time.sleep(0.05)
    os.killpg(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=240)
    return proc.returncode, stdout, stderr


def check_resume(out, before: list[bytes]) -> None:
    complete = [b for b in before if b.endswith(b"\n")]
    # the store opens (payloads validated, no leftovers of a killed write)
    grid = Grid((("speed_kmh", axis_values(SPEEDS)), ("step_length_m", axis_values(LENGTHS)),
                 ("slope_deg", (0.0,))))
    config = TableConfig("anthropomorphic", "hermite-simpson", 20, "auto", 300)
    SweepStore(out / "table.csv", grid, table_fields(walker_task("anthropomorphic")), settings=table_settings(config))
    assert not list((out / "table.warm").glob("*.tmp"))
    again = subprocess.run(command(out, 1), capture_output=True, text=True, timeout=400)
    assert again.returncode == 0, again.stderr
    assert f"{POINTS} points ({len(complete)} already done)" in again.stderr
    after = data_lines(out / "table.csv")
    assert after[:len(complete)] == complete              # nothing finished was lost or rewritten
    with open(out / "table.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    points = [(r["speed_kmh"], r["step_length_m"]) for r in rows]
    assert len(rows) == POINTS and len(set(points)) == POINTS        # every point once: none computed twice
    assert all(r["status"] == "solved" for r in rows)
    with open(out / "runs.csv", newline="") as f:
        runs = list(csv.DictReader(f))
    assert int(runs[-1]["computed"]) == POINTS - len(complete)  # the resume computed only the missing ones


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_sigint_stops_after_the_points_in_flight_and_resumes(tmp_path, workers):
    """Ctrl-C reaches the whole process group: the parent finishes and records the points
    in flight (the workers ignore SIGINT), starts no new one, exits 130."""
    out = tmp_path / "t"
    code, stdout, stderr = run_until_rows_then(out, workers=workers, sig=signal.SIGINT)
    assert code == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    before = data_lines(out / "table.csv")
    assert all(b.endswith(b"\n") for b in before) and 2 <= len(before) < POINTS
    with open(out / "table.csv", newline="") as f:
        assert all(r["status"] == "solved" for r in csv.DictReader(f))   # the interrupted point is not a failure
    check_resume(out, before)


@pytest.mark.slow
def test_sigkill_of_a_parallel_table_loses_nothing_finished(tmp_path):
    out = tmp_path / "t"
    code, _, _ = run_until_rows_then(out, workers=2, sig=signal.SIGKILL)
    assert code == -signal.SIGKILL
    before = data_lines(out / "table.csv")
    assert 2 <= len([b for b in before if b.endswith(b"\n")]) < POINTS
    check_resume(out, before)
