"""Where a batch's clips run, and its progress bar.

:func:`outcomes` yields each clip's :class:`~problems.batch.tasks.ClipOutcome` as it
finishes, from one of three places:

* ``workers=1``: this process, one clip after the other (debuggable, no pickling);
* ``workers=N > 1``: N local processes started by "spawn"
  (:func:`problems.batch.processes.map_in_processes`); the workers ignore SIGINT, so Ctrl-C
  reaches only the coordinator, which then terminates them (clips in flight are not
  recorded and run again on resume);
* ``scheduler="tcp://host:port"``: the workers of a ``dask.distributed`` cluster. The
  clips are read by the workers at the path the coordinator matched (a shared file
  system, or the same directory tree on every machine); their outputs come back to the
  coordinator as bytes, so the output directory need exist only where the coordinator
  runs. A clip whose task kills its workers (Dask gives up with ``KilledWorker``) is
  recorded as ``error`` with that reason.

A local worker process that dies (a crash in native code) stops the batch with
:class:`WorkerDied` naming the clips that were running (the finished ones are kept).
"""

from __future__ import annotations

import functools
import math
import signal
import sys
import time
from typing import Iterator, Sequence

from problems.batch.processes import ProcessDied, map_in_processes
from problems.batch.tasks import REASON_CHARS, ClipOutcome, run_clip


def outcomes(task: str, clips: Sequence[str], options: Sequence[str], workers: int = 1,
             scheduler: str | None = None) -> Iterator[ClipOutcome]:
    """Run ``task`` on every clip and yield the outcomes in the order they finish.
    Closing the generator (or an exception in the caller) stops the workers."""
    if scheduler is not None:
        yield from _dask(task, clips, options, scheduler)
    elif workers <= 1 or len(clips) <= 1:
        yield from _inline(task, clips, options)
    else:
        yield from _pool(task, clips, options, min(workers, len(clips)))


def _inline(task: str, clips: Sequence[str], options: Sequence[str]) -> Iterator[ClipOutcome]:
    """In this process. A SIGINT inside the task's native code (CasADi turns it into a
    RuntimeError that ``run_clip`` would record as an error) still interrupts the batch:
    the handler notes it, and the clip it hit is not yielded."""
    seen: list[int] = []

    def note(signum: int, frame: object) -> None:
        seen.append(signum)
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGINT, note)
    except ValueError:                             # not the main thread: no handler of ours
        previous = None
    try:
        for clip in clips:
            outcome = run_clip(task, clip, options)
            if seen:
                raise KeyboardInterrupt
            yield outcome
    finally:
        if previous is not None:
            signal.signal(signal.SIGINT, previous)


class WorkerDied(RuntimeError):
    """A local worker process died (a crash in native code): one-line message naming the
    clips that were running; they are not recorded, so a rerun tries them again."""


def _pool(task: str, clips: Sequence[str], options: Sequence[str], workers: int) -> Iterator[ClipOutcome]:
    run = functools.partial(run_clip, task, options=tuple(options))
    try:
        for _, outcome in map_in_processes(run, clips, workers):
            yield outcome
    except ProcessDied as died:
        unfinished = sorted(died.unfinished)
        raise WorkerDied(f"a worker process died (a crash in native code?) with {len(unfinished)} clip(s) "
                         f"unfinished (first {unfinished[0]}); rerun to resume, with --workers 1 to find "
                         "the clip") from None


def scheduler_problem(address: str, timeout_s: float = 20.0) -> str | None:
    """Why the Dask scheduler at ``address`` cannot be used (one line), or None: Dask not
    installed, or no scheduler answering within ``timeout_s`` seconds."""
    try:
        from dask.distributed import Client
    except ImportError:
        return '--scheduler needs Dask: pip install "dask[distributed]"'
    try:
        Client(address, timeout=timeout_s).close()
    except (OSError, ValueError, TypeError) as exc:   # TimeoutError is an OSError
        return f"--scheduler {address}: cannot reach a Dask scheduler ({' '.join(str(exc).split())[:200]})"
    return None


def _dask(task: str, clips: Sequence[str], options: Sequence[str], address: str) -> Iterator[ClipOutcome]:
    from dask.distributed import Client, as_completed

    client = Client(address, timeout=30)
    futures = [client.submit(run_clip, task, c, tuple(options), pure=False, key=f"batch-{task}-{k}-{c}")
               for k, c in enumerate(clips)]
    clip_of = dict(zip(futures, clips))
    try:
        for future in as_completed(futures):
            try:
                outcome = future.result()
            except Exception as exc:               # e.g. KilledWorker: the clip crashed its workers
                text = " ".join(f"{type(exc).__name__}: {exc}".split())[:REASON_CHARS]
                outcome = ClipOutcome(clip_of[future], "error", f"on the cluster: {text}", math.nan, math.nan, "")
            yield outcome
    finally:
        client.cancel(futures)
        client.close()


class Progress:
    """A one-line progress bar on stderr, rewritten in place with a carriage return."""

    def __init__(self, total: int, skipped: int, enabled: bool = True) -> None:
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.counts: dict[str, int] = {}
        self.start = time.perf_counter()
        self.width = 0

    def update(self, status: str | None = None) -> None:
        """Count one finished clip of ``status`` (None: just redraw)."""
        if status is not None:
            self.counts[status] = self.counts.get(status, 0) + 1
        if not self.enabled:
            return
        computed = sum(self.counts.values())
        done = self.skipped + computed
        elapsed = time.perf_counter() - self.start
        rate = computed / elapsed if elapsed > 0 else 0.0
        eta = _clock((self.total - done) / rate) if rate > 0 else "?"
        filled = int(20 * done / self.total) if self.total else 20
        counts = "  ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        line = (f"batch [{'#' * filled}{'.' * (20 - filled)}] {done}/{self.total}  {counts}"
                f"{'  ' if counts else ''}skipped {self.skipped}  ETA {eta}")
        sys.stderr.write("\r" + line.ljust(self.width))
        sys.stderr.flush()
        self.width = len(line)

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
