"""CasADi Functions evaluated column-wise on (rows, N) matrices, optionally as compiled C.

The priors step every particle at once: each Function is written for one particle (one
column) and evaluated on an (n_in, N) matrix, which CasADi maps over the columns. With a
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
        except subprocess.CalledProcessError:
            return plain
        return {f.name(): ca.external(f.name(), library) for f in functions}


def evaluate(function: ca.Function, *columns: np.ndarray) -> list[np.ndarray]:
    """Outputs of ``function`` for N particles: each input (n_in, N) (or (N,) for scalars);
    each output (n_out, N). N = 0 gives empty outputs without calling CasADi."""
    arrays = [np.atleast_2d(np.asarray(c, dtype=float)) for c in columns]
    n = arrays[0].shape[1]
    if n == 0:
        return [np.zeros((function.size1_out(i), 0)) for i in range(function.n_out())]
    arrays = [a if a.shape[0] == function.size1_in(i) else a.reshape(function.size1_in(i), n)
              for i, a in enumerate(arrays)]
    mapped = function.map(n) if n > 1 else function
    out = mapped.call([ca.DM(a) for a in arrays])
    return [np.asarray(o, dtype=float).reshape(function.size1_out(i), n) for i, o in enumerate(out)]
