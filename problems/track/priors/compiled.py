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

import hashlib
import os
import shutil
import subprocess
import tempfile
from typing import Sequence

import casadi as ca
import numpy as np


CFLAGS = ("-O2", "-shared", "-fPIC")


def compile_functions(functions: Sequence[ca.Function], name: str, compile_c: bool = True) -> dict[str, ca.Function]:
    """``{f.name(): f}``; compiled into one shared library when ``compile_c`` and gcc exist.

    The C source is generated in a private temporary directory (removed right after); the
    library is kept in the system's temporary directory under the hash of that source, the
    compiler (path and ``--version`` text) and its flags (``_library``), so a prior built again
    (every test, every evaluation case) loads it instead of running gcc again (a KW prior: ~5 s
    of gcc). A cached library that does not load (truncated, corrupt) is rebuilt once. Nothing
    is written to the working tree.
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
        source = os.path.join(tmp, f"{name}.c")
        try:
            library = _library(compiler, source, name)
            try:
                return {f.name(): ca.external(f.name(), library) for f in functions}
            except RuntimeError:  # a cached library that does not load: rebuilt once
                library = _library(compiler, source, name, rebuild=True)
                return {f.name(): ca.external(f.name(), library) for f in functions}
        except (subprocess.CalledProcessError, RuntimeError, OSError):  # compiler or loader failed: the VM is exact too
            return plain


def _library(compiler: str, source: str, name: str, rebuild: bool = False) -> str:
    """Path of the shared library of the C file ``source``: in ``_private_cache()``
    under the SHA-256 of the source, the compiler's path and ``--version`` text (a compiler
    upgraded in place gets new libraries) and ``CFLAGS``; compiled there when missing or when
    ``rebuild`` (to a unique name, then renamed: concurrent builds never see a partial file)."""
    with open(source, "rb") as f:
        key = hashlib.sha256(f.read() + "\0".join((compiler, _compiler_version(compiler), *CFLAGS)).encode()).hexdigest()[:24]
    cache = _private_cache()
    library = os.path.join(cache, f"{name}_{key}.so")
    if rebuild or not os.path.exists(library):
        fd, partial = tempfile.mkstemp(suffix=".so", dir=cache)
        os.close(fd)
        try:
            subprocess.run([compiler, *CFLAGS, "-o", partial, source, "-lm"], check=True, capture_output=True)
            os.replace(partial, library)
        finally:
            if os.path.exists(partial):
                os.remove(partial)
    return library


def _compiler_version(compiler: str) -> str:
    """``compiler --version``'s output (``subprocess.CalledProcessError`` / ``OSError`` when it
    does not run: the caller then uses CasADi's VM)."""
    return subprocess.run([compiler, "--version"], check=True, capture_output=True, text=True).stdout


def _private_cache() -> str:
    """``<tmp>/physmotion_priors_cache-<uid>``, created with mode 0o700; the libraries in it are
    loaded into the process, so a directory another user owns or can write to is refused
    (``OSError``: the caller then runs the Functions in CasADi's VM instead)."""
    uid = os.getuid() if hasattr(os, "getuid") else None
    cache = os.path.join(tempfile.gettempdir(), f"physmotion_priors_cache-{uid if uid is not None else 'user'}")
    os.makedirs(cache, mode=0o700, exist_ok=True)
    info = os.lstat(cache)
    if not os.path.isdir(cache) or os.path.islink(cache) or (uid is not None and info.st_uid != uid) or info.st_mode & 0o022:
        raise OSError(f"{cache}: not a private directory of this user; not used as the compiled-prior cache")
    return cache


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
