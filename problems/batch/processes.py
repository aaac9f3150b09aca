"""Local worker processes for a batch, read by the coordinator itself (no background thread).

:func:`map_in_processes` runs a picklable function on each item in ``workers`` spawned
processes ("spawn": CasADi and IPOPT threads do not survive a fork) and yields
``(item, result)`` in the order they finish. Each worker has its own duplex pipe: the
coordinator sends it an item, the worker sends back the result and waits for the next.

Why not :class:`concurrent.futures.ProcessPoolExecutor` (which this replaced): its results
travel over one pipe read by a manager thread. A worker terminated while it is sending a
result (Ctrl-C while a clip's output bytes are in flight) leaves that thread blocked in the
middle of a message for ever, and the interpreter joins it at exit, so an interrupted
batch printed its message and never exited. Measured by ``bench/batch_interrupt_hang.py``
(``results/bench/batch_interrupt_hang.md``; a 400 MiB result, SIGINT 1/2/3 s after the
worker's "about to send" marker, 3 runs each): the executor hung in 0/3, 3/3, 3/3 runs,
this module in none. Here the coordinator's main thread does every read, so Ctrl-C
interrupts it like any blocking call, and stopping a worker closes the coordinator's end of
its pipe: nothing is left waiting.

The workers ignore SIGINT (from before their first import), so Ctrl-C stops only the
coordinator. Items must not be ``None`` (it tells a worker to stop). A worker that dies
(a crash in native code) is seen as the end of its pipe and raised as :class:`ProcessDied`
with the items not yet yielded.
"""

from __future__ import annotations

import multiprocessing
import signal
from multiprocessing import resource_tracker
from multiprocessing.connection import Connection, wait
from typing import Callable, Iterator, Sequence, TypeVar

STOP_S = 5.0
"""Seconds a worker told to stop gets to exit before it is terminated."""

Item = TypeVar("Item")
Result = TypeVar("Result")


class ProcessDied(RuntimeError):
    """A worker process ended without sending its result; ``unfinished`` are the items
    not yet yielded (the dead worker's item among them)."""

    def __init__(self, unfinished: list) -> None:
        super().__init__(f"a worker process died with {len(unfinished)} item(s) unfinished")
        self.unfinished = unfinished


def _serve(conn: Connection, function: Callable) -> None:
    """A worker's loop: receive an item, send ``function(item)`` back, until ``None``.
    The worker starts with SIGINT blocked (:func:`_start`), so a Ctrl-C of the process
    group while it still imports is held pending; ignoring SIGINT discards it, and only
    then is it unblocked."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    while (item := conn.recv()) is not None:
        conn.send(function(item))


def map_in_processes(function: Callable[[Item], Result], items: Sequence[Item],
                     workers: int) -> Iterator[tuple[Item, Result]]:
    """Yield ``(item, function(item))`` for every item, as the ``workers`` processes finish
    them. Closing the generator (or an exception in the caller, Ctrl-C included)
    terminates the workers; items in flight are then lost, never half-returned."""
    context = multiprocessing.get_context("spawn")
    waiting = list(reversed(items))                 # pop() hands out items in order
    holding: dict[Connection, Item | None] = {}     # each worker's pipe -> the item it runs
    processes: dict[Connection, multiprocessing.process.BaseProcess] = {}
    try:
        for _ in range(max(1, min(workers, len(items)))):
            ours, theirs = context.Pipe()
            process = context.Process(target=_serve, args=(theirs, function), daemon=True)
            processes[ours] = process
            _start(process)
            theirs.close()                          # the worker's death is then EOF on ours
            holding[ours] = _hand_out(ours, waiting)
        while any(item is not None for item in holding.values()):
            for conn in wait([c for c, item in holding.items() if item is not None]):
                try:
                    result = conn.recv()
                except (EOFError, OSError):
                    raise ProcessDied(_unfinished(holding, waiting)) from None
                item = holding[conn]
                holding[conn] = _hand_out(conn, waiting)   # keep it busy while the caller stores
                yield item, result
        for conn, process in processes.items():       # all done: let the workers end themselves
            try:
                conn.send(None)
            except OSError:                         # an idle worker that died: nothing was lost
                continue
            process.join(timeout=STOP_S)
    finally:
        for conn, process in processes.items():
            if process.pid is not None:             # started
                if process.is_alive():
                    process.terminate()
                process.join()
            conn.close()


def _start(process: multiprocessing.process.BaseProcess) -> None:
    """Start a worker with SIGINT blocked in this thread meanwhile: the worker inherits the
    mask, so a Ctrl-C reaching the process group while it imports cannot kill it with a
    KeyboardInterrupt traceback; here the interrupt stays pending and is raised as soon as
    the worker has started. multiprocessing's resource tracker is started first: starting
    it inside ``process.start()`` unblocks SIGINT (CPython's ``ensure_running`` ends with
    SIG_UNBLOCK) before the worker is spawned, so the first worker of a process was spawned
    with SIGINT deliverable and could die of a Ctrl-C while importing (a CI run at c888b5a:
    "Fatal Python error: init_sys_streams" with a KeyboardInterrupt traceback)."""
    resource_tracker.ensure_running()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        process.start()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _hand_out(conn: Connection, waiting: list) -> object | None:
    """Send the next waiting item to a worker; the item it now holds (``None``: idle)."""
    if not waiting:
        return None
    item = waiting.pop()
    conn.send(item)
    return item


def _unfinished(holding: dict, waiting: list) -> list:
    return [item for item in holding.values() if item is not None] + waiting[::-1]
