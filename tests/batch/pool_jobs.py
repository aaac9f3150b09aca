"""Worker jobs for tests/batch/test_batch_processes.py: light imports, since every spawned
worker imports this module to find them."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path


def square_after(x: int) -> int:
    """``x * x`` after ``0.05 x`` seconds, so later items may finish first."""
    time.sleep(0.05 * x)
    return x * x


def die_on_two(x: int) -> int:
    """Ends its worker process without a result for item 2 (as a crash in native code)."""
    if x == 2:
        os._exit(3)
    time.sleep(0.2)
    return x


def large_result(marker: str) -> bytes:
    """A 300 MiB result, with a marker file written just before it goes back."""
    payload = bytes(300 * 2**20)
    Path(marker).write_text("sending")
    return payload


def interrupted_run(directory: str) -> int:
    """The coordinator of the Ctrl-C tests: two workers returning large results; it writes
    ``pool.started`` just before starting them; 130 and 'interrupted' on stdout when SIGINT
    arrives."""
    from problems.batch.processes import map_in_processes

    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        Path(directory, "pool.started").write_text("")
        for _ in map_in_processes(large_result, [f"{directory}/w{i}.sending" for i in range(2)], 2):
            pass
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        return 130
    return 0
