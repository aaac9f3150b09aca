"""problems.batch.processes: every item once with its result, a dead worker reported with
the unfinished items, and Ctrl-C while a large result is in flight exits at once (the
ProcessPoolExecutor it replaced hung there: bench/batch_interrupt_hang.py)."""

from __future__ import annotations

import os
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


def _coordinator(directory: Path) -> subprocess.Popen:
    """pool_jobs.interrupted_run in its own session (its process group can be signalled)."""
    code = (f"import sys; sys.path.insert(0, {str(HERE)!r}); import pool_jobs; "
            "raise SystemExit(pool_jobs.interrupted_run(sys.argv[1]))")
    return subprocess.Popen([sys.executable, "-c", code, str(directory)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _wait_for(proc: subprocess.Popen, directory: Path, pattern: str) -> None:
    deadline = time.monotonic() + 120
    while not list(directory.glob(pattern)):
        assert proc.poll() is None and time.monotonic() < deadline, f"no {pattern} file"
        time.sleep(0.005)


def _workers_sigint(pid: int) -> set[str]:
    """How the worker children of ``pid`` treat SIGINT, read from /proc (Linux): "caught"
    (Python's handler: the worker is importing) and/or "ignored" (its loop runs)."""
    states = set()
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        try:
            status = Path(f"/proc/{child}/status").read_text()
            if b"spawn_main" not in Path(f"/proc/{child}/cmdline").read_bytes():
                continue                     # multiprocessing's resource tracker
        except OSError:
            continue
        masks = {line.split()[0]: int(line.split()[1], 16) for line in status.splitlines() if line.startswith(("SigCgt:", "SigIgn:"))}
        bit = 1 << (signal.SIGINT - 1)
        states |= {"caught"} if masks["SigCgt:"] & bit else set()
        states |= {"ignored"} if masks["SigIgn:"] & bit else set()
    return states


FIRST_WORKER_MASK = """
import multiprocessing, signal, time
from problems.batch.processes import _start
worker = multiprocessing.get_context("spawn").Process(target=time.sleep, args=(30,), daemon=True)
_start(worker)
status = open(f"/proc/{worker.pid}/status").read()
blocked = int(next(line for line in status.splitlines() if line.startswith("SigBlk:")).split()[1], 16)
worker.terminate()
worker.join()
print("blocked" if blocked & (1 << (signal.SIGINT - 1)) else "deliverable")
"""


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads worker signal state from /proc")
def test_the_first_worker_of_a_process_starts_with_sigint_blocked():
    """In a fresh process the first ``process.start()`` also starts multiprocessing's
    resource tracker, whose start unblocks SIGINT before the worker is spawned (CPython's
    ``ensure_running``); ``_start`` starts the tracker first, so the worker still inherits
    the blocked mask. Read from the worker's /proc status right after its start, before its
    imports end (it never unblocks: its target is a sleep). Deterministic: without the
    tracker started first this prints 'deliverable' (the CI failure at c888b5a)."""
    done = subprocess.run([sys.executable, "-c", FIRST_WORKER_MASK], capture_output=True, text=True,
                          timeout=120, cwd=HERE.parent.parent)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["blocked"], done.stdout


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="reads worker signal state from /proc")
def test_ctrl_c_of_the_process_group_while_workers_start_stops_only_the_coordinator(tmp_path):
    """A terminal's Ctrl-C reaches every process of the group; a worker still importing
    must not die of it with a traceback (the workers start with SIGINT blocked). The signal
    is sent while a worker has Python's own SIGINT handler installed, i.e. while it
    imports. Without the blocked start a worker printed a KeyboardInterrupt traceback in 2
    of 8 probes (signal 0.2 and 0.3 s after the pool started; in the others the coordinator
    terminated it first), so this test can miss that regression; it cannot pass falsely.
    (Should a worker pass its imports between two 1-ms polls, the signal is sent at once.)"""
    proc = _coordinator(tmp_path)
    _wait_for(proc, tmp_path, "pool.started")
    deadline = time.monotonic() + 60
    while not _workers_sigint(proc.pid):
        assert proc.poll() is None and time.monotonic() < deadline, "no worker started"
        time.sleep(0.001)
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 130 and "interrupted" in out, (out, err)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err


@pytest.mark.slow
def test_ctrl_c_while_a_large_result_is_in_flight_exits_at_once(tmp_path):
    proc = _coordinator(tmp_path)
    _wait_for(proc, tmp_path, "*.sending")
    time.sleep(1.5)      # 300 MiB in flight: the executor recipe hung 3/3 here (results/bench/batch_interrupt_hang.md)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 130 and "interrupted" in out, (out, err)
