"""problems.smooth.mapped: the thread map gives the serial map's numbers and runs on at most
the threads asked for (casadi 3.8's reduce-form thread map started one thread per window).

The thread count is taken in a fresh interpreter (``python THIS_FILE``): inside a pytest-xdist
worker the runner's own threads (execnet's) can start while the count runs, and a fresh-clone
CI run once counted 3 there while the map alone never exceeded 2 in 1205 calls under load."""

import os
import subprocess
import sys
import threading
import time

import casadi as ca
import numpy as np

from problems.smooth.mapped import Mapped

WINDOWS = 240


def _function() -> ca.Function:
    x, p = ca.SX.sym("x", 12), ca.SX.sym("p", 3)
    y = x
    for _ in range(20):
        y = ca.sin(y) * ca.cos(y) + ca.sum1(p) * y
    return ca.Function("f", [x, p], [ca.densify(ca.jacobian(y, x)), y])


def _peak_threads(call, seconds: float = 0.5) -> int:
    """Most tasks of this process seen while ``call`` runs repeatedly for ``seconds``."""
    peak, done = [0], threading.Event()

    def watch() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], len(os.listdir("/proc/self/task")))
            time.sleep(0.0005)

    before = len(os.listdir("/proc/self/task"))
    w = threading.Thread(target=watch)
    w.start()
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        call()
    done.set()
    w.join()
    return peak[0] - before - 1                  # minus the watcher itself


def test_thread_map_equals_serial_and_uses_at_most_its_threads():
    f = _function()
    X = np.random.default_rng(0).normal(size=(WINDOWS, 12))
    P = np.array([0.1, -0.2, 0.05])
    serial = [r.copy() for r in Mapped(f, WINDOWS, threads=1, shared=(1,))(X, P)]
    mapped = Mapped(f, WINDOWS, threads=2, shared=(1,))
    assert all(np.array_equal(a, b) for a, b in zip(serial, mapped(X, P)))
    if os.path.isdir("/proc/self/task"):
        run = subprocess.run([sys.executable, __file__], capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        assert int(run.stdout.split()[-1]) <= 2


def _peak_threads_of_the_thread_map() -> int:
    """Most threads the 2-thread map adds while it runs repeatedly (this process has no others)."""
    X = np.random.default_rng(0).normal(size=(WINDOWS, 12))
    P = np.array([0.1, -0.2, 0.05])
    mapped = Mapped(_function(), WINDOWS, threads=2, shared=(1,))
    return _peak_threads(lambda: mapped(X, P))


if __name__ == "__main__":
    print(_peak_threads_of_the_thread_map())
