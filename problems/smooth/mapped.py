"""Mapped SX Functions evaluated straight into numpy arrays, optionally on several threads.

Calling a casadi Function with numpy arguments converts every argument and result to a
``DM`` and back, which for the Hessian blocks of a 4 s clip at 120 Hz (about 2 million
numbers per evaluation) costs a good part of the evaluation. :class:`Mapped` instead binds
numpy buffers to the mapped Function (``Function.buffer``): casadi reads the arguments
and writes the results in place.

Layout: casadi stores a ``rows x cols`` matrix column-major, which is numpy's C order of
the ``(cols, rows)`` array. A Function mapped over N windows therefore takes a repeated
``r x 1`` input as a C-ordered ``(N, r)`` array (e.g. poses ``(T, n_q)`` as they lie in x)
and writes an ``r x c`` output as ``(N, c, r)``: each window's result transposed.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def _thread_map(fn: ca.Function, n: int, threads: int, shared: set[int]) -> ca.Function:
    """``fn`` over ``n`` windows on at most ``threads`` threads, the ``shared`` inputs given once.

    casadi 3.8's ``fn.map(name, "thread", n, reduce_in, reduce_out, {"max_num_threads": k})``
    builds an MX wrapper that ignores ``max_num_threads`` and starts one thread per window on
    every call (480 threads per Hessian block of a 4 s clip at 120 Hz: slower than serial and
    an oversubscribed machine). The three-argument ``fn.map(n, "thread", k)`` is a ThreadMap
    that honours ``k``; the shared inputs are repeated into it by an MX wrapper."""
    inner = fn.map(n, "thread", threads)
    args = [ca.MX.sym(f"in{i}", fn.size1_in(i), fn.size2_in(i) * (1 if i in shared else n))
            for i in range(fn.n_in())]
    outs = inner(*[ca.repmat(a, 1, n) if i in shared else a for i, a in enumerate(args)])
    return ca.Function(f"{fn.name()}_map", args, list(outs) if isinstance(outs, (list, tuple)) else [outs])


class Mapped:
    """``fn`` mapped over ``n`` windows; the inputs listed in ``shared`` are the same for
    every window (given once); ``threads`` > 1 evaluates the windows on that many threads
    (casadi's ``thread`` map; the results do not depend on it)."""

    def __init__(self, fn: ca.Function, n: int, threads: int = 1, shared: tuple[int, ...] = ()):
        if n < 1 or threads < 1:
            raise ValueError(f"need n >= 1 and threads >= 1, got {n}, {threads}")
        self.n = int(n)
        sparse = [f"input {i}" for i in range(fn.n_in()) if not fn.sparsity_in(i).is_dense()]
        sparse += [f"output {i}" for i in range(fn.n_out()) if not fn.sparsity_out(i).is_dense()]
        if sparse:
            raise ValueError(f"{fn.name()}: buffers hold dense matrices only, {', '.join(sparse)} sparse")
        if threads > 1:
            self.fn = _thread_map(fn, self.n, int(threads), set(shared))
        else:
            self.fn = fn.map(f"{fn.name()}_map", "serial", self.n, list(shared), [])
        self._shared = set(shared)
        self._in = [fn.size1_in(i) * fn.size2_in(i) for i in range(fn.n_in())]
        self._out = [(fn.size2_out(i), fn.size1_out(i)) for i in range(fn.n_out())]
        self._buffer, self._trigger = self.fn.buffer()
        self._results = [np.empty((self.n, *shape)) for shape in self._out]

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        """Results ``(n, cols, rows)`` of the windows given C-contiguous float64 arguments
        of ``n`` x (the input's size) numbers each (a shared input: its size). The result
        arrays are this object's and are overwritten by the next call (fresh ones each
        call cost page faults: tens of MB per Hessian)."""
        if len(args) != len(self._in):
            raise ValueError(f"{self.fn.name()} takes {len(self._in)} arguments, got {len(args)}")
        held = []
        for i, a in enumerate(args):
            a = np.ascontiguousarray(a, dtype=float)
            size = self._in[i] * (1 if i in self._shared else self.n)
            if a.size != size:
                raise ValueError(f"{self.fn.name()} argument {i}: {size} numbers expected, got {a.size}")
            held.append(a)
            self._buffer.set_arg(i, memoryview(a.reshape(-1)))
        for i, o in enumerate(self._results):
            self._buffer.set_res(i, memoryview(o.reshape(-1)))
        self._trigger()
        return self._results
