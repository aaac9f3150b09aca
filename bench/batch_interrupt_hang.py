"""Ctrl-C while a worker sends a large result: does the batch's process pool exit?

``python -m bench.batch_interrupt_hang [--runs 3] [--mib 400] [--delays 1.0 2.0]``

Side by side, the same scenario on two pools: ``executor``, the
:class:`concurrent.futures.ProcessPoolExecutor` recipe ``problems.batch.backends`` used
until this bench (shutdown(wait=False, cancel_futures=True), then terminate the workers),
and ``processes``, :func:`problems.batch.processes.map_in_processes`. Two workers each
return ``--mib`` MiB after 0.5 s; each writes a marker file just before returning, and
``--delays`` seconds after the first marker the coordinator gets SIGINT, i.e. while a
result is being pickled or sent. A run "hangs" if the coordinator has not exited 30 s
after the signal (it is then killed). This is the failure the fresh-clone CI saw once in
``test_killed_batch_resumes_without_loss_or_recomputation[SIGINT]``, where the result is a
clip's output bytes. The machine may be shared: only the hang counts are compared.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import multiprocessing
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

POOLS = ("executor", "processes")
HANG_S = 30.0


def large_result(marker: str) -> bytes:
    """A worker's job: wait 0.5 s, mark that the result is about to go back, return it."""
    time.sleep(0.5)
    payload = bytes(int(os.environ["BENCH_MIB"]) * 2**20)
    Path(marker).write_text("sending")
    return payload


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _executor_pool(markers: list[str]) -> None:
    """The recipe ``problems.batch.backends._pool`` used before ``problems.batch.processes``."""
    before = set(multiprocessing.active_children())
    executor = concurrent.futures.ProcessPoolExecutor(len(markers), mp_context=multiprocessing.get_context("spawn"),
                                                      initializer=_ignore_sigint)
    futures = [executor.submit(large_result, m) for m in markers]
    try:
        for future in concurrent.futures.as_completed(futures):
            future.result()
    finally:
        executor.shutdown(wait=False, cancel_futures=True)
        for process in set(multiprocessing.active_children()) - before:
            process.terminate()
            process.join()


def _processes_pool(markers: list[str]) -> None:
    from problems.batch.processes import map_in_processes

    for _ in map_in_processes(large_result, markers, len(markers)):
        pass


def _child(pool: str, directory: Path) -> int:
    signal.signal(signal.SIGINT, signal.default_int_handler)
    markers = [str(directory / f"worker{i}.sending") for i in range(2)]
    try:
        (_executor_pool if pool == "executor" else _processes_pool)(markers)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        return 130
    return 0


def one_run(pool: str, delay_s: float, mib: int) -> tuple[str, float]:
    """``("exited", seconds from SIGINT to exit)`` or ``("hung", 30.0)``."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, BENCH_MIB=str(mib))
        proc = subprocess.Popen([sys.executable, "-m", "bench.batch_interrupt_hang", "--child", pool, tmp],
                                env=env, stdout=subprocess.DEVNULL, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        while not list(Path(tmp).glob("*.sending")):
            if proc.poll() is not None:
                raise RuntimeError(f"{pool} child exited with {proc.returncode} before sending")
            time.sleep(0.01)
        time.sleep(delay_s)
        proc.send_signal(signal.SIGINT)
        start = time.perf_counter()
        try:
            proc.wait(timeout=HANG_S)
            return "exited", time.perf_counter() - start
        except subprocess.TimeoutExpired:
            subprocess.run(["pkill", "-9", "-P", str(proc.pid)], check=False)
            proc.kill()
            proc.wait()
            return "hung", HANG_S


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3, help="runs per pool and delay")
    parser.add_argument("--mib", type=int, default=400, help="size of each worker's result, MiB")
    parser.add_argument("--delays", type=float, nargs="+", default=[1.0, 2.0],
                        help="seconds from the first 'about to send' marker to SIGINT")
    parser.add_argument("--child", nargs=2, metavar=("POOL", "DIR"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        return _child(args.child[0], Path(args.child[1]))
    if args.runs < 1 or args.mib < 1 or min(args.delays) < 0:
        parser.error("--runs and --mib must be >= 1 and --delays >= 0")
    print(f"# SIGINT while a {args.mib} MiB result is in flight; hang = no exit {HANG_S:.0f} s after the signal")
    print("pool       delay_s  runs  hung  exit_s_max")
    for delay in args.delays:
        for pool in POOLS:
            runs = [one_run(pool, delay, args.mib) for _ in range(args.runs)]
            hung = sum(r[0] == "hung" for r in runs)
            exits = [s for r, s in runs if r == "exited"]
            print(f"{pool:10s} {delay:7.2f} {args.runs:5d} {hung:5d}  "
                  + (f"{max(exits):10.2f}" if exits else "         -"), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
