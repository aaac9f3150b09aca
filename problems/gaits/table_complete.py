"""Finishing a gait table at the code version it was computed with (issue 16 item 2: every
grid point computed, every unsolved row with evidence), by scheduler rules only: what one
point's search does (:func:`problems.gaits.table_points.solve_point`) is unchanged, so the
new rows belong to the same code version as the old ones.

Two choosers, drop-in replacements for :func:`problems.gaits.table_schedule.choose` in
``run_table(chooser=...)``:

- :func:`choose_complete` (``--complete``): only points WITHOUT a row, never a retry of a
  failed row. A point with a solved grid neighbour starts from it as in ``choose``; a point
  without one (the continuation cannot reach it: in the committed KW table df44c21 13 points
  below +4.3 deg, all next to failures only) starts from the NEAREST solved point in grid
  steps (two or more steps away), first-pass budget, its note naming that start and its
  distance (the start is also the row's ``warm_from``).
- :class:`EvidenceRetry` (``--evidence-retry``): each failed row whose search was ended by
  the hard limit before any candidate's result was noted (rows from before the worker's
  journal, ``table_journal``), or crashed, is computed once more from its nearest solved neighbour
  with the journal on, so the row then says which sequences were started and what each gave.
"""

from __future__ import annotations

from collections.abc import Mapping

from ocp.grid import Grid, Index
from problems.gaits.table_schedule import FIRST_PASS_S, NEAR_FAILURE_S, Pick, _source_key, _steps, choose

NO_RESULT = "no candidate's result"
"""The hard-limit evidence of a search ended before the worker noted anything."""

RERUN_NOTE = "re-run for evidence (the earlier attempt was ended without any candidate's result)"


def nearest_solved(grid: Grid, idx: Index, solved: set[Index]) -> Index | None:
    """The solved point fewest grid steps from ``idx``; ties: differing last on the later
    axes first (``table_schedule._source_key``'s preference), then the smaller index."""
    if not solved:
        return None
    return min(solved, key=lambda s: (_steps(idx, s), *_source_key(idx, s)))


def _fmt(grid: Grid, idx: Index) -> str:
    p = grid.point(idx)
    return ", ".join(f"{p[n]:g}" for n in grid.names)


def choose_complete(grid: Grid, solved: set[Index], failed: Mapping[Index, frozenset[Index]], busy: set[Index],
                    seed: Index, max_point_s: float, near_failure_s: float = NEAR_FAILURE_S,
                    first_pass_s: float = FIRST_PASS_S, exhausted: Mapping[Index, float] | None = None,
                    prior: frozenset[Index] = frozenset()) -> Pick | None:
    """The next point without a row: ``choose``'s rules 0-2 (no retries, failed rows are
    final), then a point with no solved neighbour from :func:`nearest_solved` (fewest steps
    first, then nearest the seed). None when every point has a row or is in flight."""
    every = frozenset(grid.indices())
    pick = choose(grid, solved, {idx: every for idx in failed}, busy, seed, max_point_s, near_failure_s,
                  first_pass_s, {}, prior)
    if pick is not None or not solved:
        return pick
    waiting = []
    for idx in grid.indices():
        if idx in solved or idx in failed or idx in busy:
            continue
        source = nearest_solved(grid, idx, solved)
        waiting.append(((_steps(idx, source), _steps(idx, seed), idx), source))
    if not waiting:
        return None
    (steps, _, idx), source = min(waiting)
    budget = min(max_point_s, first_pass_s)
    return Pick(idx, source, budget, False,
                f"no solved grid neighbour: warm from the nearest solved point ({_fmt(grid, source)}), "
                f"{steps} grid steps away, budget {budget:g} s")


def needs_evidence(row: Mapping[str, str]) -> bool:
    """A failed row whose own (latest) attempt was ended without any candidate's result, or
    crashed (status 'error: ...') without the crash's evidence (``table_journal.crash_row``;
    session 9's 5/0.6/+4.3 ZeroDivisionError row holds only its budget note), and that was
    not re-run for evidence before."""
    current = row.get("evidence", "").split("earlier attempt:")[0]
    crashed = row.get("status", "").startswith("error:") and "search crashed" not in current
    ended = NO_RESULT in current or crashed
    return row.get("status") != "solved" and ended and RERUN_NOTE not in row.get("evidence", "")


class EvidenceRetry:
    """Chooser that re-runs each row of ``rows`` that :func:`needs_evidence` once (nearest
    the seed first), warm from its nearest solved grid neighbour (``_source_key``; the same
    start as before is allowed: the aim is the journal), with the near-failure budget."""

    def __init__(self, rows: Mapping[Index, Mapping[str, str]]):
        self.pending = {idx for idx, row in rows.items() if needs_evidence(row)}

    def __call__(self, grid: Grid, solved: set[Index], failed: Mapping[Index, frozenset[Index]], busy: set[Index],
                 seed: Index, max_point_s: float, near_failure_s: float = NEAR_FAILURE_S,
                 first_pass_s: float = FIRST_PASS_S, exhausted: Mapping[Index, float] | None = None,
                 prior: frozenset[Index] = frozenset()) -> Pick | None:
        ready = []
        for idx in self.pending:
            if idx in busy or idx in solved:
                continue
            good = [nb for nb in grid.neighbours(idx) if nb in solved]
            if good:
                ready.append(((_steps(idx, seed), idx), min(good, key=lambda nb: _source_key(idx, nb))))
        if not ready:
            return None
        (_, idx), source = min(ready)
        self.pending.discard(idx)
        budget = min(max_point_s, near_failure_s)
        return Pick(idx, source, budget, True, f"{RERUN_NOTE}, from ({_fmt(grid, source)}), budget {budget:g} s")
