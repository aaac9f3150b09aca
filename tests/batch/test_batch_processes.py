"""problems.batch.processes: every item once with its result, a dead worker reported with
the unfinished items, and Ctrl-C while a large result is in flight exits at once (the
ProcessPoolExecutor it replaced hung there: bench/batch_interrupt_hang.py)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pool_jobs
from problems.batch.processes import ProcessDied, map_in_processes

HERE = Path(__file__).resolve().parent


def test_every_item_once_with_its_result():
    items = [4, 0, 3, 1, 2]
    got = list(map_in_processes(pool_jobs.square_after, items, workers=2))
    assert sorted(got) == sorted((x, x * x) for x in items)


def test_a_dead_worker_is_reported_with_the_items_not_yielded():
    items = [0, 1, 2, 3]
    yielded = []
    with pytest.raises(ProcessDied) as died:
        for item, result in map_in_processes(pool_jobs.die_on_two, items, workers=2):
            assert result == item
            yielded.append(item)
    assert 2 in died.value.unfinished
    assert sorted(yielded + died.value.unfinished) == items


@pytest.mark.slow
def test_ctrl_c_while_a_large_result_is_in_flight_exits_at_once(tmp_path):
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); import pool_jobs; "
            "raise SystemExit(pool_jobs.interrupted_run(sys.argv[1]))")
    proc = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)], stdout=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob("*.sending")):
        assert proc.poll() is None and time.monotonic() < deadline, "no worker reached its send"
        time.sleep(0.01)
    time.sleep(1.5)      # the 300 MiB result is being sent: the executor recipe hung here at load 6
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=20)
    assert proc.returncode == 130 and "interrupted" in out
