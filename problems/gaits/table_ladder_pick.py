"""Which failed row the ladder retry stage (``problems.gaits.table_ladder``) computes next,
and from which solved point: the stage's chooser for ``table_schedule.run_table``
(points are grid indices; distances in grid steps, ``ladder_distance``)."""

from __future__ import annotations

import re
from collections.abc import Mapping

from ocp.grid import Grid, Index
from problems.gaits.table_complete import _fmt
from problems.gaits.table_schedule import FIRST_PASS_S, NEAR_FAILURE_S, Pick, _steps

SLOPE_WEIGHT = 1.5
"""A grid step in slope counts 1.5 steps in ``ladder_distance``: along slope the table's
first pass solved fewest of its failed points' neighbours (``table_time``'s split)."""
MAX_DISTANCE = 4.0
"""Sources farther than this ``ladder_distance`` are not tried."""
ATTEMPTS = 2
DIRECTIONS = ((0,), (1,), (0, 1))
"""With ``order='direction'``: the grid axes a source may differ in, the order sources are
taken in (speed, then step length, then both; any source that changes the slope after
them): on the committed KW table 42 of 95 ladders from a speed neighbour solved their row,
22 of 74 from a step one, 3 of 10 from both, 4 of 56 from any that changes the slope
(``bench.gaits_failures_order``)."""
ORDERS = ("distance", "direction")
SAFETY_S = 1200.0
"""Default scheduler budget (s) of one ladder: not a cap on any solve, only the hard
limit's base (1.5 x + 60 s) that ends a hung worker."""


def ladder_distance(a: Index, b: Index, slope_axis: int = 2) -> float:
    """Grid steps from ``a`` to ``b``, a slope step counting ``SLOPE_WEIGHT``."""
    return float(sum(abs(i - j) * (SLOPE_WEIGHT if k == slope_axis else 1.0) for k, (i, j) in enumerate(zip(a, b))))


_NOTE = re.compile(r"ladder retry stage from \(([-+0-9.e]+), ([-+0-9.e]+), ([-+0-9.e]+)\)")


def laddered_from(grid: Grid, row: Mapping[str, str]) -> set[Index]:
    """The grid points a row's ladders started from (the stage's notes in its evidence)."""
    found = set()
    for match in _NOTE.finditer(row.get("evidence", "")):
        try:
            found.add(grid.index(dict(zip(grid.names, (float(v) for v in match.groups())))))
        except ValueError:
            continue
    return found


class LadderRetry:
    """Chooser (``table_schedule.run_table``) that gives each failed row of ``rows`` up to
    ``attempts`` ladders, each from a solved point (``solved`` as the run goes, so points
    the stage solves are sources too) it was not laddered from before, nearest first
    (``ladder_distance`` <= ``max_distance``); among the rows ready, the one with the
    nearest source first, then nearest the seed (``order='direction'``: the source's direction
    in ``DIRECTIONS`` first, then its distance). With ``new`` a row gets at most that many
    ladders in this run instead (from sources not in its evidence), whatever it had before:
    a breadth-first pass over the rows."""

    def __init__(self, grid: Grid, rows: Mapping[Index, Mapping[str, str]], attempts: int = ATTEMPTS,
                 max_distance: float = MAX_DISTANCE, budget_s: float = SAFETY_S, only: set[Index] | None = None,
                 sources: set[Index] | None = None, again: bool = False, new: int | None = None,
                 order: str = "distance"):
        self.pending = {idx for idx, row in rows.items() if row.get("status") != "solved" and (only is None or idx in only)}
        self.sources = sources
        """None, or the only solved points ladders may start from (``--sources``)."""
        self.tried: dict[Index, set[Index]] = {idx: set() if again else laddered_from(grid, rows[idx])
                                               for idx in self.pending}
        """Failed point -> the sources of its ladders so far (also those of an earlier run of
        the stage, read from its evidence: a resumed stage does not repeat them)."""
        self.attempts, self.max_distance, self.budget_s = attempts, max_distance, budget_s
        self.cap = {idx: attempts if new is None else len(tried) + new for idx, tried in self.tried.items()}
        """Failed point -> the number of sources its ladders may have by the end of this run."""
        self.order = order
        self.unusable = {idx for idx, row in rows.items() if "+touch:" in row.get("candidates", "")}
        """Solved points that are no source: a touch retry's optimum has another layout."""

    def __call__(self, grid: Grid, solved: set[Index], failed: Mapping[Index, frozenset[Index]], busy: set[Index],
                 seed: Index, max_point_s: float, near_failure_s: float = NEAR_FAILURE_S,
                 first_pass_s: float = FIRST_PASS_S, exhausted: Mapping[Index, float] | None = None,
                 prior: frozenset[Index] = frozenset()) -> Pick | None:
        ready = []
        for idx in self.pending - busy - solved:
            if len(self.tried[idx]) >= self.cap[idx]:
                continue
            near = [(self._rank(idx, s), ladder_distance(idx, s), _steps(s, seed), s) for s in solved - busy - self.unusable
                    if s not in self.tried[idx] and (self.sources is None or s in self.sources)]
            near = [n for n in near if n[1] <= self.max_distance]
            if near:
                rank, distance, _, source = min(near)
                ready.append((rank, distance, _steps(idx, seed), idx, source))
        if not ready:
            return None
        _, distance, _, idx, source = min(ready)
        self.tried[idx].add(source)
        return Pick(idx, source, self.budget_s, True,
                    f"ladder retry stage from ({_fmt(grid, source)}), {distance:g} weighted grid steps, "
                    f"attempt {len(self.tried[idx])} of {self.cap[idx]}")

    def forget(self, pick: Pick) -> None:
        """A pick lost with the workers (another point's hard limit ended them): its source
        counts as not tried, so the row gets that ladder again (``run_table`` calls this)."""
        self.tried.get(pick.index, set()).discard(pick.source)

    def _rank(self, idx: Index, source: Index) -> int:
        """0 for every source by distance; by direction, its place in ``DIRECTIONS``."""
        if self.order != "direction":
            return 0
        axes = tuple(k for k, (i, j) in enumerate(zip(idx, source)) if i != j)
        return DIRECTIONS.index(axes) if axes in DIRECTIONS else len(DIRECTIONS)
