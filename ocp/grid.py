"""Rectangular grids of named parameters and the order to solve them by continuation.

* ``Grid``: named axes of finite, strictly monotonic values; points, indices, neighbours.
* ``continuation_order``: breadth-first from a seed point, so every point after the first
  has a parent that is a grid neighbour solved before it; its solution is the warm start.

Model-agnostic, like everything in :mod:`ocp`; :mod:`ocp.sweep` runs a grid.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

Index = tuple[int, ...]
Point = dict[str, float]

_MATCH_RTOL = 1e-9
_MATCH_ATOL = 1e-12


@dataclass(frozen=True)
class Grid:
    """A rectangular grid of named parameter axes, e.g. ``(("speed", (0.8, 1.0, ...)), ...)``.

    Values on each axis must be finite and strictly monotonic (increasing or decreasing):
    continuation walks between index neighbours, which are only physical neighbours when
    each axis is ordered. Values are stored as Python floats.

    Point order (``points()``, ``indices()``) is C order: the last axis varies fastest.
    Neighbours are at Manhattan distance 1 in index space (one axis changes by one step):
    a continuation step then changes one parameter at a time, which is the step most
    likely to keep the previous solution inside the new problem's region of convergence,
    and every grid point still has a neighbour (Chebyshev neighbours would add diagonal
    steps that change two parameters at once).
    """

    axes: tuple[tuple[str, tuple[float, ...]], ...]

    def __post_init__(self) -> None:
        axes = tuple(self.axes)
        if not axes:
            raise ValueError("a Grid needs at least one axis")
        normalized = []
        for axis in axes:
            if len(axis) != 2:
                raise ValueError(f"each axis is a (name, values) pair, got {axis!r}")
            name, values = axis
            if not isinstance(name, str) or not name:
                raise ValueError(f"axis names must be non-empty strings, got {name!r}")
            vals = tuple(float(v) for v in np.asarray(values, dtype=float).ravel())
            if not vals:
                raise ValueError(f"axis {name!r} has no values")
            if not all(math.isfinite(v) for v in vals):
                raise ValueError(f"axis {name!r} has non-finite values: {vals}")
            steps = np.diff(vals)
            if len(vals) > 1 and not (np.all(steps > 0) or np.all(steps < 0)):
                raise ValueError(f"axis {name!r} must be strictly monotonic, got {vals}")
            normalized.append((name, vals))
        names = [n for n, _ in normalized]
        if len(set(names)) != len(names):
            raise ValueError(f"axis names must be unique, got {names}")
        object.__setattr__(self, "axes", tuple(normalized))

    @classmethod
    def of(cls, **axes: Iterable[float]) -> Grid:
        """``Grid.of(speed=[...], step=[...])``: axes in keyword order."""
        return cls(tuple((name, tuple(values)) for name, values in axes.items()))

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(values) for _, values in self.axes)

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def indices(self) -> list[Index]:
        """All grid indices in C order (last axis fastest)."""
        return [tuple(int(i) for i in idx) for idx in np.ndindex(*self.shape)]

    def points(self) -> list[Point]:
        """All points as ``{axis name: value}`` dicts, in the order of ``indices()``."""
        return [self.point(idx) for idx in self.indices()]

    def point(self, idx: Sequence[int]) -> Point:
        """The point at a grid index."""
        idx = self._check(idx)
        return {name: values[i] for (name, values), i in zip(self.axes, idx)}

    def index(self, point: Mapping[str, float]) -> Index:
        """The grid index of a point (keys other than the axis names are ignored).

        Values match to a relative tolerance of 1e-9, so ``0.1 + 0.2`` finds ``0.3``.
        Raises ValueError when a name is missing or a value is not on its axis.
        """
        idx = []
        for name, values in self.axes:
            if name not in point:
                raise ValueError(f"point {dict(point)!r} has no value for axis {name!r}")
            v = float(point[name])
            for i, x in enumerate(values):
                if v == x or math.isclose(v, x, rel_tol=_MATCH_RTOL, abs_tol=_MATCH_ATOL):
                    idx.append(i)
                    break
            else:
                raise ValueError(f"{name}={v!r} is not on the grid axis {values}")
        return tuple(idx)

    def neighbours(self, idx: Sequence[int]) -> list[Index]:
        """Grid indices at Manhattan distance 1 from ``idx``, axis by axis, minus before plus."""
        idx = self._check(idx)
        out = []
        for axis, n in enumerate(self.shape):
            for step in (-1, 1):
                j = idx[axis] + step
                if 0 <= j < n:
                    out.append(idx[:axis] + (j,) + idx[axis + 1:])
        return out

    def centre(self) -> Index:
        """The middle index of every axis (the upper middle for an even count)."""
        return tuple(n // 2 for n in self.shape)

    def _check(self, idx: Sequence[int]) -> Index:
        idx = tuple(int(i) for i in idx)
        if len(idx) != len(self.shape) or not all(0 <= i < n for i, n in zip(idx, self.shape)):
            raise ValueError(f"index {idx} is not in a grid of shape {self.shape}")
        return idx


def continuation_order(grid: Grid, seed_index: Sequence[int] | None = None) -> list[tuple[Index, Index | None]]:
    """The order in which to solve a grid: breadth-first from ``seed_index`` (default: centre).

    Returns ``[(index, parent), ...]`` covering every grid index once; the first entry is
    the seed with parent None, and every other parent is a Manhattan neighbour that comes
    earlier in the list, so its solution exists when the point is solved. Breadth-first
    keeps each point's continuation path from the seed as short as possible (the path
    length is the Manhattan distance to the seed), which limits the accumulation of
    drift along long continuation chains and makes the frontier wide early for parallel
    workers. Deterministic: neighbours are visited in ``Grid.neighbours`` order.
    """
    seed = grid.centre() if seed_index is None else grid._check(seed_index)
    order: list[tuple[Index, Index | None]] = [(seed, None)]
    seen = {seed}
    queue = deque([seed])
    while queue:
        current = queue.popleft()
        for nb in grid.neighbours(current):
            if nb not in seen:
                seen.add(nb)
                order.append((nb, current))
                queue.append(nb)
    return order
