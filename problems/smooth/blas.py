"""The thread count of every OpenBLAS in the process, limited for the smoother's solves.

A smoothing run here loads three OpenBLAS copies, each of which starts a worker thread per
core when it is loaded: numpy's (``libscipy_openblas64_``: the Hessian's and the
certificate's per-window ``np.matmul`` products), scipy's (``libscipy_openblas``) and
casadi's (``libcasadi-tp-openblas``, loaded with casadi's IPOPT plugin: the ``dgemm_``,
``dtrsm_`` and ``dgemv_`` of IPOPT's MUMPS factorisations). The per-window products are
small, so those threads only cost: on 0.5 s of the run to 120 Hz (afbe051,
``results/bench/smooth_levers_blas_*``) one OpenBLAS thread took 48.9 s CPU against 143.8 s
with the default threads, with the same iterates to the last digit.

:func:`blas_threads` sets each copy's count through its own exported ``*_set_num_threads``
in every loaded library whose file name contains "openblas" (threadpoolctl 3.8.0 matches
the prefixes ``libopenblas`` and ``libscipy_openblas`` and misses casadi's copy, the one
IPOPT calls) and restores it on exit. Linux: the loaded libraries are read from
``/proc/self/maps``; elsewhere nothing is found and nothing changes.
"""

from __future__ import annotations

import ctypes
import os
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import casadi as ca

SYMBOLS = (("openblas_get_num_threads", "openblas_set_num_threads"),
           ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
           ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
           ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"))
"""(get, set) thread-count functions an OpenBLAS exports, by build (plain, 64-bit-integer
suffixed, numpy's and scipy's prefixed wheels)."""
MAPS = Path("/proc/self/maps")


@dataclass(frozen=True)
class Blas:
    """One loaded OpenBLAS: its file and its thread-count getter and setter."""

    path: str
    get: Callable[[], int]
    set: Callable[[int], None]


def loaded_blas() -> list[Blas]:
    """Every OpenBLAS loaded in this process (each file once)."""
    if not MAPS.exists():
        return []
    paths = set()
    for line in MAPS.read_text().splitlines():
        fields = line.split(maxsplit=5)                   # address perms offset dev inode path
        if len(fields) == 6 and "openblas" in Path(fields[5]).name.lower():
            paths.add(fields[5].strip())
    found = []
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_LOCAL)
        except OSError:                                   # deleted or not a loadable object
            continue
        for get_name, set_name in SYMBOLS:
            if hasattr(lib, get_name) and hasattr(lib, set_name):
                getter, setter = getattr(lib, get_name), getattr(lib, set_name)
                getter.restype, getter.argtypes = ctypes.c_int, []
                setter.restype, setter.argtypes = None, [ctypes.c_int]
                found.append(Blas(path, getter, setter))
                break
    return found


@contextmanager
def blas_threads(threads: int | None) -> Iterator[list[Blas]]:
    """Run the body with every OpenBLAS of the process on ``threads`` threads (None: leave
    them as they are), casadi's IPOPT plugin loaded first so that its copy is among them;
    yields the libraries set. The previous counts are restored on exit."""
    if threads is None:
        yield []
        return
    if threads < 1:
        raise ValueError(f"BLAS threads must be >= 1 or None, got {threads!r}")
    x = ca.SX.sym("x")
    ca.nlpsol("blas_load", "ipopt", {"x": x, "f": x * x})     # loads the plugin once (load_nlpsol warns after)
    libraries = loaded_blas()
    before = [lib.get() for lib in libraries]
    try:
        for lib in libraries:
            lib.set(threads)
        yield libraries
    finally:
        for lib, count in zip(libraries, before):
            lib.set(count)
