"""Benchmark: does the smoother's BLAS thread limit reach the threads that do the work (issue 12 item 6)?

``python -m bench.smooth_blas_reach [--out results/bench/smooth_blas_reach.md]`` in a fresh
process: the OpenBLAS worker threads are found as the threads that appear when numpy is
imported (numpy's ``libscipy_openblas64_``) and when casadi loads its IPOPT plugin (casadi's
``libcasadi-tp-openblas``, which IPOPT's MUMPS links for ``dgemm_``, ``dtrsm_``, ``dgemv_``);
then, with OpenBLAS's own thread counts and inside :func:`problems.smooth.blas.blas_threads`
(1 thread), the CPU ticks (``/proc/self/task/TID/stat``, 10 ms) each worker spends in

* ``numpy matmul``: 10 products of 600 x 600 matrices (``np.matmul``, as the Hessian's blocks);
* ``casadi dgemm_``: 10 such products by casadi's OpenBLAS's own ``dgemm_`` (ctypes);
* ``IPOPT solve``: a dense convex problem of 200 unknowns (its KKT matrix one dense MUMPS
  front), with the objective it reaches (``repr``: a change of BLAS threads may change the
  last digits of a dense factorisation).

Before each workload the workers are let go quiet (no tick for 0.2 s): an OpenBLAS worker
busy-waits after its last job, and that spin, charged right after the default's products, was
counted against the limit (5-8 ticks, idle machine) until it was waited out.
A worker that spends no tick with the limit and some without is the one the limit holds.
Linux only (``/proc``). Writes the markdown table atomically; ``--json`` prints the numbers.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import time
from pathlib import Path

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "smooth_blas_reach.md"
N_MATMUL, N_IPOPT, REPEAT = 600, 200, 10


def _tasks() -> set[str]:
    return set(os.listdir("/proc/self/task"))


def _ticks(tids: set[str]) -> int:
    """User + system CPU ticks of the threads ``tids`` of this process."""
    total = 0
    for tid in tids:
        fields = Path(f"/proc/self/task/{tid}/stat").read_text().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])
    return total


def _quiet(tids: set[str], settle_s: float = 0.2, limit_s: float = 5.0) -> None:
    """Wait until the threads ``tids`` spend no tick for ``settle_s`` (at most ``limit_s``): an
    OpenBLAS worker busy-waits for a while after its last job before it sleeps, so ticks
    counted right after other work would be that spin, not the next workload's."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        t = _ticks(tids)
        time.sleep(settle_s)
        if _ticks(tids) == t:
            return


def measure() -> dict:
    """The workers' ticks per workload, OpenBLAS's default threads then the limit (module docstring).
    Must run in a process that has not imported numpy or casadi yet."""
    if "numpy" in sys.modules or "casadi" in sys.modules:
        raise RuntimeError("measure() needs a fresh process (numpy or casadi already imported)")
    before = _tasks()
    import numpy as np
    numpy_workers = _tasks() - before
    before = _tasks()
    import casadi as ca
    x1 = ca.SX.sym("x")
    ca.nlpsol("load", "ipopt", {"x": x1, "f": x1 * x1})
    casadi_workers = _tasks() - before
    from problems.smooth.blas import blas_threads, loaded_blas
    (casadi_blas,) = [b for b in loaded_blas() if "casadi" in Path(b.path).name]
    dgemm = ctypes.CDLL(casadi_blas.path, mode=os.RTLD_NOLOAD).dgemm_
    rng = np.random.default_rng(0)
    a = np.asfortranarray(rng.standard_normal((N_MATMUL, N_MATMUL)))
    c = np.zeros_like(a, order="F")
    n, one, zero, no = ctypes.c_int(N_MATMUL), ctypes.c_double(1.0), ctypes.c_double(0.0), ctypes.c_char(b"N")
    ptr = lambda m: m.ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
    m = rng.standard_normal((N_IPOPT, N_IPOPT))
    x = ca.MX.sym("x", N_IPOPT)
    f = 0.5 * ca.dot(x, ca.mtimes(ca.DM(m @ m.T / N_IPOPT + np.eye(N_IPOPT)), x)) + ca.sum1(x) + 0.01 * ca.sumsqr(x) ** 2
    solver = ca.nlpsol("dense", "ipopt", {"x": x, "f": f}, {"print_time": False, "ipopt.print_level": 0,
                                                             "ipopt.sb": "yes"})

    def workloads() -> dict:
        row = {}
        _quiet(numpy_workers | casadi_workers)
        t = _ticks(numpy_workers)
        for _ in range(REPEAT):
            np.matmul(a, a)
        row["numpy matmul"] = {"numpy worker ticks": _ticks(numpy_workers) - t}
        _quiet(numpy_workers | casadi_workers)
        t = _ticks(casadi_workers)
        for _ in range(REPEAT):
            dgemm(ctypes.byref(no), ctypes.byref(no), ctypes.byref(n), ctypes.byref(n), ctypes.byref(n),
                  ctypes.byref(one), ptr(a), ctypes.byref(n), ptr(a), ctypes.byref(n), ctypes.byref(zero), ptr(c),
                  ctypes.byref(n))
        row["casadi dgemm_"] = {"casadi worker ticks": _ticks(casadi_workers) - t,
                                "matches numpy": bool(np.allclose(c, a @ a))}
        _quiet(numpy_workers | casadi_workers)
        t = _ticks(casadi_workers)
        out = solver(x0=np.zeros(N_IPOPT))
        row["IPOPT solve"] = {"casadi worker ticks": _ticks(casadi_workers) - t, "objective": repr(float(out["f"])),
                              "status": solver.stats()["return_status"]}
        return row

    report = {"numpy workers": len(numpy_workers), "casadi workers": len(casadi_workers),
              "libraries": [Path(b.path).name for b in loaded_blas()], "default": workloads()}
    with blas_threads(1) as libraries:
        report["threads under the limit"] = {Path(b.path).name: b.get() for b in libraries}
        report["limit 1"] = workloads()
    report["threads after"] = {Path(b.path).name: b.get() for b in loaded_blas()}
    return report


def markdown(report: dict) -> str:
    """The report of :func:`measure` as the Markdown table of ``results/bench/smooth_blas_reach.md``."""
    lines = ["# Does the smoother's OpenBLAS limit reach the worker threads? (`python -m bench.smooth_blas_reach`)", "",
             f"One fresh process on the shared 2-core machine (load {os.getloadavg()[0]:.1f}); OpenBLAS copies "
             f"loaded: {', '.join(report['libraries'])}; worker threads started by numpy's: "
             f"{report['numpy workers']}, by casadi's (IPOPT plugin): {report['casadi workers']}; thread counts "
             f"inside `blas_threads(1)`: {report['threads under the limit']}, after it: {report['threads after']}.", "",
             "| workload | OpenBLAS threads | worker CPU ticks (10 ms) | result |", "|---|---|---|---|"]
    for label, key in (("default", "OpenBLAS's default"), ("limit 1", "limit 1")):
        for work, row in report[label].items():
            ticks = next(v for k, v in row.items() if k.endswith("ticks"))
            result = row.get("objective", "") + (f" ({row['status']})" if "status" in row else "")
            result += "" if "matches numpy" not in row else f"C = A A: {row['matches numpy']}"
            lines.append(f"| {work} | {key} | {ticks} | {result} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """The command: measure in this (fresh) process, then print JSON or write the table; exit 0."""
    parser = argparse.ArgumentParser(prog="python -m bench.smooth_blas_reach", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT, help="markdown table (default results/bench/smooth_blas_reach.md)")
    parser.add_argument("--json", action="store_true", help="print the numbers as JSON instead of writing the table")
    args = parser.parse_args(argv)
    report = measure()
    if args.json:
        print(json.dumps(report))
        return 0
    from problems.common.atomic import atomic_path
    with atomic_path(args.out) as tmp:
        tmp.write_text(markdown(report))
    print(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
