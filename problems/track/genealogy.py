"""Ancestry of the particles: per-frame records and parent links, pruned to the living tree.

The MAP trajectory of the tracker is the path of the particle with the largest final
weight traced back through its ancestors. Storing every particle's record (its joints,
(N, J, 3)) at every frame would cost N * T * J * 3 numbers; but after a few resampling
steps all living particles descend from few ancestors (the genealogy coalesces), so only
the rows that still have a living descendant are kept. ``prune`` drops the others
(path storage in the manner of Jacob, Murray & Rubenthaler 2015), keeping memory at
O(N + T * width of the coalesced tree) instead of O(N T).
"""

from __future__ import annotations

import numpy as np


class Genealogy:
    """Append-only per-frame records with parent indices into the previous frame's rows.

    Frame 0's rows have no parent. For frame t > 0, ``parents[t][r]`` is the row of frame
    t - 1 that row r of frame t descends from. The living particles are rows of the last
    frame; after ``prune`` they are given by the returned index map.
    """

    def __init__(self) -> None:
        self._records: list[np.ndarray] = []
        self._parents: list[np.ndarray | None] = []

    @property
    def n_frames(self) -> int:
        return len(self._records)

    def append(self, records: np.ndarray, parents: np.ndarray | None) -> None:
        """Add a frame: ``records`` (n, ...) and ``parents`` (n,) rows of the previous frame."""
        if (parents is None) != (not self._records):
            raise ValueError("only the first frame has no parents")
        self._records.append(records)
        self._parents.append(None if parents is None else np.asarray(parents, dtype=np.int64))

    def trace(self, row: int) -> np.ndarray:
        """(T, ...) records of the path ending at ``row`` of the last frame."""
        path = []
        for t in range(self.n_frames - 1, -1, -1):
            path.append(self._records[t][row])
            if t > 0:
                row = int(self._parents[t][row])
        return np.stack(path[::-1])

    def prune(self, alive: np.ndarray) -> np.ndarray:
        """Keep only the ancestors of last-frame rows ``alive``.

        Returns the map old row -> new row for the last frame (-1 for dropped rows), so the
        caller can renumber its particles.
        """
        keep = np.unique(np.asarray(alive, dtype=np.int64))
        last_map = np.full(self._records[-1].shape[0], -1, dtype=np.int64)
        last_map[keep] = np.arange(keep.size)
        for t in range(self.n_frames - 1, -1, -1):
            self._records[t] = self._records[t][keep]
            parents = self._parents[t]
            if parents is None:
                break
            kept_parents = parents[keep]
            keep_prev, new_parents = np.unique(kept_parents, return_inverse=True)
            self._parents[t] = new_parents.reshape(-1)
            keep = keep_prev
        return last_map

    def stored_rows(self) -> int:
        """Total number of rows held (for memory reports)."""
        return sum(r.shape[0] for r in self._records)
