"""The worker processes of a gait table (:mod:`problems.gaits.table_schedule`): spawned
workers that ignore SIGINT (only the scheduler decides what an interrupt means), started
with the signal blocked, and ended at once when a point overruns its hard limit."""

from __future__ import annotations

import multiprocessing
import signal
from concurrent.futures import ProcessPoolExecutor
from typing import Any


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """``workers`` spawned processes that ignore SIGINT (:func:`ignore_sigint`)."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=ignore_sigint)


def end_workers(pool: ProcessPoolExecutor) -> None:
    """End the workers at once (Python 3.11's executor cannot cancel a running task)."""
    processes = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()


def ignore_sigint() -> None:
    """Worker initializer: only the parent decides what an interrupt means. The worker was
    started with SIGINT blocked (:func:`submit`), so an interrupt while it imports is held
    pending; ignoring it discards that, and then it is safe to unblock."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def submit(pool: ProcessPoolExecutor, *args: Any) -> Any:
    """``pool.submit(*args)`` with SIGINT blocked in this thread meanwhile: the executor
    starts "spawn" workers inside ``submit``, and a worker inherits the signal mask, so a
    Ctrl-C reaching the process group while a worker still imports the package (before
    its initializer runs) cannot kill it with a KeyboardInterrupt and break the pool. In
    the parent the interrupt stays pending and is handled as soon as ``submit`` returns."""
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        return pool.submit(*args)
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
