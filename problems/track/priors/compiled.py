"""CasADi Functions evaluated column-wise on (rows, N) matrices, optionally as compiled C.

The priors step every particle at once: each Function is written for one particle (one
column) and evaluated on an (n_in, N) matrix (a C-ordered (N, n_in) numpy array, one
particle per row), which CasADi maps over the columns. With a
C compiler on the PATH, the Functions are code-generated and compiled (gcc -O2, no
fast-math, so results are bitwise those of the same C code called on one column) and
loaded with ``casadi.external``; without one they run in CasADi's SX virtual machine.
Either way a per-particle call of the same Function gives identical numbers.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from typing import Sequence

import casadi as ca
import numpy as np


def compile_functions(functions: Sequence[ca.Function], name: str, compile_c: bool = True) -> dict[str, ca.Function]:
    """``{f.name(): f}``; compiled into one shared library when ``compile_c`` and gcc exist.

    The library lives in a private temporary directory that is removed right after loading
    (the loaded code stays mapped), so nothing is written to the working tree.
    """
    plain = {f.name(): f for f in functions}
    compiler = shutil.which("gcc") or shutil.which("cc")
    if not compile_c or compiler is None:
        return plain
    with tempfile.TemporaryDirectory(prefix="physmotion_priors_") as tmp:
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for f in functions:
            generator.add(f)
        generator.generate(tmp + os.sep)
        library = os.path.join(tmp, f"{name}.so")
        try:
            subprocess.run([compiler, "-O2", "-shared", "-fPIC", "-o", library, os.path.join(tmp, f"{name}.c"), "-lm"],
                           check=True, capture_output=True)
            return {f.name(): ca.external(f.name(), library) for f in functions}
        except (subprocess.CalledProcessError, RuntimeError):  # compiler or loader failed: the VM is exact too
            return plain


MAX_CACHED_MAPS = 512


def evaluate(function: ca.Function, *rows: np.ndarray, maps: dict | None = None) -> list[np.ndarray]:
    """Outputs of ``function`` for N particles: input i is (N, n_in_i) (or (N,) when
    n_in_i = 1), one particle per row; output i is (N, n_out_i). A C-ordered (N, n) array is
    exactly the column-major (n, N) matrix CasADi maps over, so the arrays are handed over
    without copies through ``Function.buffer``. ``maps`` (owned by the caller) caches the
    mapped Functions by (name, N), at most ``MAX_CACHED_MAPS``. N = 0 returns empty outputs."""
    n = np.shape(rows[0])[0]
    outs = [np.zeros((n, function.size1_out(i))) for i in range(function.n_out())]
    if n == 0:
        return outs
    args = [np.ascontiguousarray(np.asarray(r, dtype=float).reshape(n, function.size1_in(i)))
            for i, r in enumerate(rows)]
    buffer, run = _mapped(function, n, maps).buffer()
    for i, a in enumerate(args):
        buffer.set_arg(i, memoryview(a))
    for i, o in enumerate(outs):
        buffer.set_res(i, memoryview(o))
    run()
    return outs


def _mapped(function: ca.Function, n: int, maps: dict | None) -> ca.Function:
    if n == 1:
        return function
    if maps is None:
        return function.map(n)
    key = (function.name(), n)
    if key not in maps:
        if len(maps) >= MAX_CACHED_MAPS:
            maps.clear()
        maps[key] = function.map(n)
    return maps[key]
