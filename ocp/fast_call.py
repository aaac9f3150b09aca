"""Repeated numeric evaluation of one CasADi Function from Python at a fraction of the
cost of ``f(x, ...)``.

An ordinary call converts every NumPy argument to a ``DM`` and every result back, which
for the walkers' small right-hand sides costs about 20 times the evaluation itself
(measured on the Kneed Walker's ``ode_limited``, 1152 instructions: 850 us per plain call,
44 us through the buffer, on the loaded 2-core machine). :class:`BufferedFunction` binds
preallocated NumPy arrays to the Function's evaluation buffer once
(``casadi.Function.buffer``) and copies the arguments in and the results out: the same
virtual machine evaluates the same expression, so results are bitwise those of a plain
call. One object per evaluating owner (not shared between threads)."""

from __future__ import annotations

import casadi as ca
import numpy as np


class BufferedFunction:
    """``function`` evaluated through bound NumPy buffers. Inputs must be dense (any
    array-like of the input's size, read in column-major order, as CasADi does); each
    call returns fresh dense float arrays shaped as the outputs (rows, columns), sparse
    outputs scattered into zeros."""

    def __init__(self, function: ca.Function):
        for i in range(function.n_in()):
            if function.nnz_in(i) != function.numel_in(i):
                raise ValueError(f"{function.name()}: input {i} is sparse; BufferedFunction needs dense inputs")
        self.name = function.name()
        self._buffer, self._trigger = function.buffer()
        self._args = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._results = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, array in enumerate(self._args):
            self._buffer.set_arg(i, memoryview(array))
        for i, array in enumerate(self._results):
            self._buffer.set_res(i, memoryview(array))
        self._shapes = [(function.size1_out(i), function.size2_out(i)) for i in range(function.n_out())]
        self._scatter = []
        for i in range(function.n_out()):
            sparsity = function.sparsity_out(i)
            self._scatter.append(None if sparsity.is_dense() else sparsity.get_triplet())

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        if len(args) != len(self._args):
            raise TypeError(f"{self.name} takes {len(self._args)} arguments, got {len(args)}")
        for target, value in zip(self._args, args):
            target[:] = np.ravel(np.asarray(value, dtype=float), order="F")
        self._trigger()
        out = []
        for values, shape, scatter in zip(self._results, self._shapes, self._scatter):
            if scatter is None:
                out.append(values.reshape(shape, order="F").copy())
            else:
                dense = np.zeros(shape)
                dense[scatter[0], scatter[1]] = values
                out.append(dense)
        return tuple(out)
