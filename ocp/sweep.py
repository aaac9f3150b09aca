"""Parameter sweeps for gait tables: a grid, a continuation order, a resumable store, workers.

A sweep solves one expensive problem per point of a rectangular grid of named parameters
(e.g. speed x step length x slope). Three pieces of data, each usable alone:

* ``Grid`` (:mod:`ocp.grid`): named axes of finite, strictly monotonic values; points,
  indices, neighbours.
* ``continuation_order`` (:mod:`ocp.grid`): breadth-first from a seed point, so every
  point after the first has a parent that is a grid neighbour solved before it; its
  solution is the warm start.
* ``SweepStore`` (:mod:`ocp.sweep_store`): a CSV file with one row per finished point, appended (flush + fsync) as
  each point finishes, and a directory of ``.npy`` warm-start payloads (no pickle). On
  open it reads what is there, so an interrupted sweep resumes where it stopped.

``run_sweep`` ties them together: it skips finished points, submits a point only once its
parent has finished, passes the parent's payload as the warm start, and runs the solves
in-process (``workers=1``), in spawned processes, or on a Dask cluster.

Model-agnostic: nothing here knows about walkers or NLPs. A solve is any top-level
(picklable) callable ``solve_point(point, warm) -> (row, payload)``.
"""

from __future__ import annotations

import heapq
import math
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as _wait_futures
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ocp.grid import Grid, Index, Point, continuation_order
from ocp.sweep_store import SweepStore

SolvePoint = Callable[[Point, np.ndarray | None], tuple[Mapping[str, Any], np.ndarray | None]]

_STATUS_CHARS = 300


@dataclass(frozen=True)
class SweepSummary:
    """What a ``run_sweep`` call did: ``skipped`` were already stored; ``solved`` returned
    a payload, ``failed`` did not (including points whose solve raised)."""

    total: int
    skipped: int
    solved: int
    failed: int
    wall_seconds: float
    interrupted: bool = False
    """A SIGINT stopped the sweep: the points in flight were finished and recorded, no
    new one was started; rerun to compute the rest."""

    @property
    def computed(self) -> int:
        return self.solved + self.failed

    @property
    def points_per_second(self) -> float:
        return self.computed / self.wall_seconds if self.wall_seconds > 0 else 0.0


def _one_line(exc: BaseException) -> str:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= _STATUS_CHARS else text[:_STATUS_CHARS - 3] + "..."


def _solve_one(solve_point: SolvePoint, point: Point, warm: np.ndarray | None
               ) -> tuple[dict[str, Any], np.ndarray | None, float]:
    """Run one solve (in a worker): an exception becomes the status ``error: <message>``."""
    start = time.perf_counter()
    try:
        row, payload = solve_point(dict(point), None if warm is None else np.array(warm, dtype=float))
        row = dict(row)
        if payload is not None:
            payload = np.array(payload, dtype=float)
            if payload.ndim != 1:
                raise ValueError(f"solve_point returned a payload of shape {payload.shape}, not 1-D")
    except Exception as exc:                       # a failed solve is data, not a crash
        row, payload = {"status": "error: " + _one_line(exc)}, None
    return row, payload, time.perf_counter() - start


class _Backend(Protocol):
    capacity: int

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any: ...
    def wait_any(self, futures: list[Any]) -> Iterable[Any]: ...
    def close(self, abandon: bool = False) -> None: ...


class _Interrupts:
    """SIGINT during a sweep, in the main thread: the first one asks the sweep to stop
    after the points in flight (a solve is never cut, so whatever is recorded is a real
    result: CasADi turns an interrupt inside a function call into an ordinary error that
    would otherwise be recorded as a failed point); the second raises KeyboardInterrupt
    and the points in flight are abandoned, not recorded. Elsewhere (another thread, or
    SIGINT ignored) nothing is installed."""

    def __init__(self) -> None:
        self.count = 0
        self._previous: Any = None

    def __enter__(self) -> _Interrupts:
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) not in (signal.SIG_IGN, None):
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt
        sys.stderr.write("\ninterrupted: finishing the points in flight, then stopping "
                         "(interrupt again to abandon them)\n")
        sys.stderr.flush()

    def __exit__(self, *exc: Any) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


class _InlineBackend:
    """``workers=1``: solve in this process, at submission (debuggable, no pickling)."""

    def __init__(self) -> None:
        self.capacity = 1

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        future: Future = Future()
        future.set_result(fn(*args))
        return future

    def wait_any(self, futures: list[Any]) -> Iterable[Any]:
        return futures

    def close(self, abandon: bool = False) -> None:
        pass


def _ignore_sigint() -> None:
    """Worker initializer: a terminal's Ctrl-C reaches the whole process group; only the
    parent decides what an interrupt means (see ``run_sweep``)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _PoolBackend:
    """Local processes started by "spawn": CasADi/IPOPT threads do not survive a fork."""

    def __init__(self, workers: int) -> None:
        self.capacity = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_ignore_sigint)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        return self._pool.submit(fn, *args)

    def wait_any(self, futures: list[Any]) -> Iterable[Any]:
        return _wait_futures(futures, return_when=FIRST_COMPLETED).done

    def close(self, abandon: bool = False) -> None:
        if abandon:
            # Python 3.11's executor cannot stop a running task: end the workers themselves
            processes = list(getattr(self._pool, "_processes", {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            return
        self._pool.shutdown(wait=True, cancel_futures=True)


class _DaskBackend:
    """A Dask cluster: ``Client(address).submit``; capacity = its threads unless given."""

    def __init__(self, address: str, workers: int | None) -> None:
        try:
            from dask.distributed import Client, wait
        except ImportError as exc:
            raise RuntimeError(
                f'scheduler={address!r} needs Dask: pip install "dask[distributed]"') from exc
        self._client = Client(address)
        self._wait = wait
        threads = sum(self._client.nthreads().values())
        self.capacity = workers if workers is not None else max(1, threads)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self._client.submit(fn, *args, pure=False)

    def wait_any(self, futures: list[Any]) -> Iterable[Any]:
        return self._wait(futures, return_when="FIRST_COMPLETED").done

    def close(self, abandon: bool = False) -> None:
        self._client.close()


class _Progress:
    """A one-line progress bar on stderr, rewritten in place with a carriage return."""

    def __init__(self, total: int, skipped: int, enabled: bool) -> None:
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.start = time.perf_counter()
        self.last = -math.inf
        self.width = 0

    def update(self, solved: int, failed: int, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.1):
            return
        self.last = now
        done = self.skipped + solved + failed
        computed = solved + failed
        rate = computed / (now - self.start) if now > self.start else 0.0
        remaining = self.total - done
        eta = _clock(remaining / rate) if rate > 0 else "?"
        filled = int(20 * done / self.total) if self.total else 20
        line = (f"sweep [{'#' * filled}{'.' * (20 - filled)}] {done}/{self.total}  "
                f"solved {solved}  failed {failed}  skipped {self.skipped}  "
                f"{rate:.2f} pt/s  ETA {eta}")
        sys.stderr.write("\r" + line.ljust(self.width))
        sys.stderr.flush()
        self.width = len(line)

    def close(self, solved: int, failed: int) -> None:
        if self.enabled:
            self.update(solved, failed, force=True)
            sys.stderr.write("\n")
            sys.stderr.flush()


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def _warm_source(idx: Index, parent: Index | None, ok: set[Index], grid: Grid,
                 rank: Mapping[Index, int]) -> Index | None:
    """Parent if it succeeded, else the earliest-ordered successful neighbour, else None."""
    if parent is not None and parent in ok:
        return parent
    candidates = [nb for nb in grid.neighbours(idx) if nb in ok]
    return min(candidates, key=rank.__getitem__) if candidates else None


def run_sweep(grid: Grid, solve_point: SolvePoint, store: SweepStore, workers: int | None = None,
              seed_index: Sequence[int] | None = None, progress: bool = True,
              scheduler: str | None = None) -> SweepSummary:
    """Solve every grid point not yet in ``store``, by continuation, and record each one.

    ``solve_point(point, warm) -> (row, payload)``: ``point`` is ``{axis: value}``,
    ``warm`` the payload of an already-solved neighbour (or None); ``row`` is a flat dict
    of the store's fields, including ``status``; ``payload`` a 1-D float array for warm
    starts, or None when the point failed. It must be a top-level function (or a
    ``functools.partial`` of one) so that worker processes can unpickle it; scripts that
    call run_sweep with workers > 1 need the ``if __name__ == "__main__":`` guard.

    Order: ``continuation_order(grid, seed_index)``. A point is submitted only when its
    parent has finished (in this run or a previous one); it is warm-started from the
    parent's payload, or, if the parent failed, from the earliest-ordered successful
    neighbour that has finished, else cold. Finished points (any status) are skipped,
    so rerunning after an interruption computes only the missing points; failed points
    are not retried (delete their rows to retry them).

    Where: ``workers=1`` solves in this process; ``workers > 1`` (default
    ``os.cpu_count()``) in that many spawned processes (one solve per process at a time:
    CasADi and IPOPT are not fork-safe); ``scheduler="tcp://host:port"`` on a Dask
    cluster (``workers`` then caps the solves in flight, default: the cluster's threads).

    An exception raised by ``solve_point`` is recorded as the status ``"error: <message>"``
    and the sweep goes on. A first SIGINT (Ctrl-C) stops it gracefully: no new point is
    started, the points in flight finish and are recorded, and the summary says
    ``interrupted``; a second SIGINT raises KeyboardInterrupt at once. Anything else (a
    dead worker process, an unpicklable ``solve_point``, a row with unknown keys) stops
    the sweep; points in flight are not recorded and are solved again on the next run.
    Killed outright (SIGKILL), the store keeps every point recorded before (see
    :class:`ocp.sweep_store.SweepStore`).
    """
    if store.grid != grid:
        raise ValueError("the store was opened for a different grid")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    start = time.perf_counter()
    order = continuation_order(grid, seed_index)
    rank = {idx: k for k, (idx, _) in enumerate(order)}
    parent_of = dict(order)
    finished = set(store.done())
    ok = {idx for idx in finished if store.has_payload(idx)}
    todo = [idx for idx, _ in order if idx not in finished]

    ready: list[tuple[int, Index]] = []
    waiting: dict[Index, list[Index]] = {}
    for idx in todo:
        parent = parent_of[idx]
        if parent is None or parent in finished:
            heapq.heappush(ready, (rank[idx], idx))
        else:
            waiting.setdefault(parent, []).append(idx)

    solved = failed = 0
    bar = _Progress(grid.size, len(finished), progress)
    interrupts = _Interrupts()
    if todo:
        backend = _make_backend(solve_point, workers, scheduler, len(todo))
        pending: dict[Any, tuple[Index, Index | None]] = {}
        with interrupts:
            abandon = True
            try:
                bar.update(0, 0, force=True)
                while (ready and not interrupts.count) or pending:
                    while ready and len(pending) < backend.capacity and not interrupts.count:
                        _, idx = heapq.heappop(ready)
                        source = _warm_source(idx, parent_of[idx], ok, grid, rank)
                        warm = None if source is None else store.payload(source)
                        future = backend.submit(_solve_one, solve_point, grid.point(idx), warm)
                        pending[future] = (idx, source)
                    for future in sorted(backend.wait_any(list(pending)), key=lambda f: rank[pending[f][0]]):
                        idx, source = pending.pop(future)
                        row, payload, seconds = future.result()
                        if interrupts.count > 1:   # cut by the second interrupt: not a result
                            raise KeyboardInterrupt
                        store.append(idx, row, payload, warm_from=source, seconds=seconds)
                        finished.add(idx)
                        if payload is not None:
                            ok.add(idx)
                            solved += 1
                        else:
                            failed += 1
                        for child in waiting.pop(idx, ()):
                            heapq.heappush(ready, (rank[child], child))
                        bar.update(solved, failed)
                abandon = False
            finally:
                backend.close(abandon=abandon)
                bar.close(solved, failed)
    return SweepSummary(total=grid.size, skipped=grid.size - len(todo), solved=solved,
                        failed=failed, wall_seconds=time.perf_counter() - start,
                        interrupted=interrupts.count > 0)


def _make_backend(solve_point: SolvePoint, workers: int | None, scheduler: str | None,
                  n_todo: int) -> _Backend:
    if scheduler is not None:
        return _DaskBackend(scheduler, workers)
    n = min(workers or os.cpu_count() or 1, n_todo)
    if n == 1:
        return _InlineBackend()
    try:
        pickle.dumps(solve_point)
    except Exception as exc:                       # fail before starting any process
        raise TypeError("solve_point must be picklable for workers > 1 (a top-level function "
                        f"or a functools.partial of one): {_one_line(exc)}") from exc
    return _PoolBackend(n)
