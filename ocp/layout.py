"""Named blocks of decision variables <-> one flat decision vector, with bounds and guesses."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass
class _Block:
    name: str
    shape: tuple[int, int]
    offset: int
    lower: np.ndarray
    upper: np.ndarray

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


@dataclass
class Layout:
    """Ordered named blocks; a block of shape (rows, cols) is stored row-major.

    Build with ``add``; then ``symbols()`` gives one MX vector and a dict of its blocks as
    matrices, ``pack`` and ``unpack`` convert between dicts of arrays and flat vectors.
    """

    blocks: dict[str, _Block] = field(default_factory=dict)
    size: int = 0

    def add(self, name: str, shape: tuple[int, int], lower=-np.inf, upper=np.inf) -> None:
        if name in self.blocks:
            raise ValueError(f"block {name!r} already defined")
        n = shape[0] * shape[1]
        lo = np.broadcast_to(np.asarray(lower, dtype=float), shape).astype(float).ravel()
        hi = np.broadcast_to(np.asarray(upper, dtype=float), shape).astype(float).ravel()
        self.blocks[name] = _Block(name, shape, self.size, lo, hi)
        self.size += n

    def symbols(self) -> tuple[ca.MX, dict[str, ca.MX]]:
        w = ca.MX.sym("w", self.size)
        parts = {}
        for b in self.blocks.values():
            flat = w[b.offset : b.offset + b.size]
            parts[b.name] = ca.reshape(flat, b.shape[1], b.shape[0]).T
        return w, parts

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lower = np.concatenate([b.lower for b in self.blocks.values()]) if self.blocks else np.zeros(0)
        upper = np.concatenate([b.upper for b in self.blocks.values()]) if self.blocks else np.zeros(0)
        return lower, upper

    def pack(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """Flat vector from a dict of arrays; missing blocks are zero, shapes must match."""
        w = np.zeros(self.size)
        for name, value in values.items():
            b = self.blocks[name]
            w[b.offset : b.offset + b.size] = np.broadcast_to(np.asarray(value, dtype=float), b.shape).ravel()
        return w

    def unpack(self, w: np.ndarray) -> dict[str, np.ndarray]:
        w = np.asarray(w, dtype=float).ravel()
        return {b.name: w[b.offset : b.offset + b.size].reshape(b.shape) for b in self.blocks.values()}
