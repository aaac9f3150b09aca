"""The order a gait table's points are solved in, where each starts from and how long it
may take: continuation that follows the solved region and spends little where it fails.

Measured on the thesis-setting Kneed Walker table (85 points, ``results/gaits/kneed``,
one breadth-first order from 5 km/h, 0.7 m, level): 6 failed points took 3036 s of the
5710 s of point time (median 557 s, up to 918 s: failures burn their whole budget) while
the 79 solved took median 19 s, max 138 s. Breadth-first order also walks straight into
a region that fails (the +4.3 deg row came next), one 600-s failure after another.
So, one point at a time per worker, :func:`choose` picks

0. with ``prior`` (``--warm-table``: recomputing a table after a code change), a point
   the earlier table solved, warm from that optimum at the same point, first-pass budget;
1. a point none of whose grid neighbours failed, with the most solved neighbours first
   (a point surrounded by solved ones is nearly an interpolation), then the nearest to
   the seed in grid steps; its warm start is a solved neighbour (one grid step away,
   preferred axis: see ``_source_key``), with the first-pass budget ``FIRST_PASS_S``;
2. only then a point next to a failure, with the cut budget ``near_failure_s``;
3. last, a *retry* of a failed point, only from a solved neighbour it has not been
   started from yet (the starts a row was given are read from its ``warm_from`` and
   ``evidence``), with the cut budget; a retry replaces the row (solved or failed, its
   evidence keeps the earlier attempt's); ``retry_all`` (after a code fix) forgets the
   starts tried before, once;
4. a failed point whose last attempt ran out of a budget below ``max_point_s`` is retried
   once more with the full budget (``ran_out_of``). Any other failed point is not retried.

A search still running after 1.5 x its budget + 60 s (``hard_limit``) is ended and recorded
as failed, saying so (the other points in flight end with the workers and are chosen again;
a stage's chooser with a ``forget(pick)`` method is told); with ``journal`` the limit counts from when the worker started the
point (not from its submission: a spawned worker imports first, ``STARTUP_S``), and the
evidence gets what the worker had noted (each knee sequence's start and outcome, the one
in flight: :mod:`problems.gaits.table_journal`).
A point without any solved neighbour waits (the seed, when nothing is solved, starts cold).
Every cut budget is written into the row's evidence with the neighbours that failed. Solves
run in spawned workers even for one worker: a SIGINT then only reaches this process, which
stops starting points and lets those in flight finish (inside IPOPT it would cut the solve).
"""

from __future__ import annotations

import csv
import os
import re
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocp.grid import Grid, Index
from ocp.sweep import SweepSummary
from ocp.sweep_store import SweepStore, parse_index
from problems.gaits.table_journal import STARTED, crash_row, journal_text, mark_started, started_at
from problems.gaits.table_pool import end_workers, submit, worker_pool

FIRST_PASS_S = 120.0
"""Budget (s) of a point's first attempt away from failures: of the 125 solved points of
the 144-row KW table (11:40 UTC, load 5-60) 4 took more than 120 s (95 % within 103 s),
while its 19 failures took 82-918 s, median 274 s (240 s before: the hard limit let a
failure run 420 s); a point that runs out of it is retried with the table's full budget
``max_point_s`` when nothing else is left."""

NEAR_FAILURE_S = 120.0
"""Budget (s) of a point next to a failed one and of a retry (measured as ``FIRST_PASS_S``; 200 s before)."""

HARD_LIMIT_FACTOR, HARD_LIMIT_EXTRA_S = 1.5, 60.0
"""A point's search is ended after 1.5 x its budget + 60 s. Before 7e29025 each IPOPT
solve of a search (warm, continuation steps, cold fallback) got the whole budget (a
failed KW point with the 600-s budget took 777 s at load 24); since, the budget is one
deadline, but the last iterations of a failing solve can still overrun it (a 60-s cap
stopped after 94 s)."""

STARTUP_S = 120.0
"""With a journal, a point whose worker has not started it (still importing) is ended only
after its hard limit + this long (s) since its submission."""

_START = re.compile(r"\(([-+0-9.e]+) km/h, ([-+0-9.e]+) m, ([-+0-9.e]+) deg\)")


@dataclass(frozen=True)
class Pick:
    """The next point to solve: its index, warm-start source (None: cold), wall-time
    budget (s), whether it replaces a failed row, and the note for its evidence."""

    index: Index
    source: Index | None
    budget_s: float
    retry: bool
    note: str


def tried_starts(grid: Grid, row: Mapping[str, str]) -> frozenset[Index]:
    """The grid points a stored row's candidates were started from: its ``warm_from`` and
    every '(km/h, m, deg)' its evidence names (off-grid points are ignored)."""
    found = set()
    source = parse_index(row.get("warm_from", ""))
    if source is not None:
        found.add(source)
    for match in _START.finditer(row.get("evidence", "")):
        try:
            found.add(grid.index(dict(zip(grid.names, (float(v) for v in match.groups())))))
        except ValueError:
            continue
    return frozenset(found)


def _source_key(idx: Index, nb: Index) -> tuple[int, Index]:
    """Preference among solved neighbours as warm starts: the last axis that differs
    first (for the KW table: slope, then step length, then speed; warm starts along them
    took median 19, 21 and 60 s on the 85-point table, solved 43/46, 25/27, 10/11)."""
    axis = next(a for a in range(len(idx)) if idx[a] != nb[a])
    return -axis, nb


def _steps(a: Index, b: Index) -> int:
    return sum(abs(i - j) for i, j in zip(a, b))


def choose(grid: Grid, solved: set[Index], failed: Mapping[Index, frozenset[Index]], busy: set[Index],
           seed: Index, max_point_s: float, near_failure_s: float = NEAR_FAILURE_S,
           first_pass_s: float = FIRST_PASS_S, exhausted: Mapping[Index, float] | None = None,
           prior: frozenset[Index] = frozenset()) -> Pick | None:
    """The next point to solve (rules in the module docstring), or None when nothing can
    start now. ``solved``: points with a payload; ``failed``: failed point -> the starts
    it was given; ``busy``: points in flight (neither chosen nor used as a source);
    ``exhausted``: failed point -> the budget its last attempt ran out of; ``prior``:
    points an earlier table solved, each started first from that optimum (source None,
    its note says so), nearest the seed first."""
    exhausted = exhausted or {}
    waiting = sorted((_steps(idx, seed), idx) for idx in prior
                     if idx not in solved and idx not in failed and idx not in busy)
    if waiting:
        return Pick(waiting[0][1], None, min(max_point_s, first_pass_s), False,
                    f"warm from the earlier table's optimum at this point, budget {min(max_point_s, first_pass_s):g} s")

    def fmt(idx: Index) -> str:
        p = grid.point(idx)
        return ", ".join(f"{p[n]:g}" for n in grid.names)

    if not solved:
        if seed in failed or seed in busy:
            return None
        return Pick(seed, None, max_point_s, False, "")
    fresh, retries, longer = [], [], []
    for idx in grid.indices():
        if idx in solved or idx in busy:
            continue
        neighbours = grid.neighbours(idx)
        good = [nb for nb in neighbours if nb in solved]
        if not good:
            continue
        bad = [nb for nb in neighbours if nb in failed]
        nearest = min(good, key=lambda nb: _source_key(idx, nb))
        if idx in failed:
            new = [nb for nb in good if nb not in failed[idx]]
            if new:
                start = min(new, key=lambda nb: _source_key(idx, nb))
                retries.append(((-len(new), _steps(idx, seed), idx), start))
            elif exhausted.get(idx, max_point_s) < max_point_s:
                longer.append(((_steps(idx, seed), idx), nearest))
            continue
        fresh.append(((bool(bad), -len(good), _steps(idx, seed), idx), nearest, bad))
    if fresh:
        (near_failure, *_rest, idx), source, bad = min(fresh)
        if not near_failure:
            budget = min(max_point_s, first_pass_s)
            return Pick(idx, source, budget, False, "" if budget >= max_point_s else
                        f"budget {budget:g} s (first pass; the full {max_point_s:g} s on a retry if it runs out)")
        budget = min(max_point_s, near_failure_s)
        return Pick(idx, source, budget, False,
                    f"budget cut to {budget:g} s (of {max_point_s:g} s): neighbour(s) "
                    + "; ".join(f"({fmt(nb)})" for nb in bad) + " failed")
    if retries:
        (*_rest, idx), source = min(retries)
        budget = min(max_point_s, near_failure_s)
        return Pick(idx, source, budget, True,
                    f"retry from the newly solved neighbour ({fmt(source)}), budget {budget:g} s")
    if longer:
        (*_rest, idx), source = min(longer)
        return Pick(idx, source, max_point_s, True,
                    f"retry with the full budget {max_point_s:g} s: the last attempt ran out of its "
                    f"{exhausted[idx]:g} s")
    return None


_BUDGET = re.compile(r"budget (?:cut to )?([0-9.]+) s")
_RAN_OUT = ("Maximum_WallTime_Exceeded", "budget was spent", "over the hard limit")


def ran_out_of(row: Mapping[str, str], max_point_s: float) -> float | None:
    """The budget (s) a failed row's last attempt ran out of (IPOPT's wall cap, the
    point's budget spent, or the hard limit), or None if it did not run out. The budget
    is the scheduler's note in the evidence (``budget ... s``), else ``max_point_s``."""
    current = row.get("evidence", "").split("earlier attempt:")[0]
    if not any(mark in current for mark in _RAN_OUT):
        return None
    found = _BUDGET.search(current)
    return float(found.group(1)) if found else max_point_s


def hard_limit(budget_s: float, extra_s: float = HARD_LIMIT_EXTRA_S) -> float:
    """Wall time (s) after which a point's worker is ended and the point recorded as
    failed: ``HARD_LIMIT_FACTOR`` x its budget + ``extra_s``."""
    return HARD_LIMIT_FACTOR * budget_s + extra_s


def _timed(solve: Callable, budget_s: float, point: dict, warm: np.ndarray | None,
           progress: str | None = None) -> tuple[dict, Any, float]:
    """Run ``solve(budget_s, point, warm[, progress=journal path])`` in a worker; an exception is a failed point."""
    start = time.perf_counter()
    if progress is not None:
        mark_started(progress)
    try:
        row, payload = solve(budget_s, point, warm) if progress is None else solve(budget_s, point, warm,
                                                                                   progress=progress)
        row = dict(row)
    except Exception as exc:                       # a failed solve is data, not a crash
        row, payload = crash_row(exc, progress), None
    return row, payload, time.perf_counter() - start


def drop_row(store: SweepStore, idx: Index) -> SweepStore:
    """``store`` with the row of ``idx`` removed from its CSV (atomic rewrite) and its
    payload deleted, reopened; used just before a retry's new row is appended."""
    path = store.path
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    names = store.grid.names
    keep = [r for r in body if _row_index(store.grid, dict(zip(header, r)), names) != idx]
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(keep)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    return SweepStore(path, store.grid, store.fields, settings=store.settings)


def _row_index(grid: Grid, row: Mapping[str, str], names: tuple[str, ...]) -> Index | None:
    try:
        return grid.index({n: float(row[n]) for n in names})
    except ValueError:
        return None


def run_table(grid: Grid, solve: Callable, store: SweepStore, seed: Index, max_point_s: float,
              workers: int = 1, near_failure_s: float = NEAR_FAILURE_S, retry_all: bool = False,
              hard_extra_s: float = HARD_LIMIT_EXTRA_S, first_pass_s: float = FIRST_PASS_S,
              prior: Mapping[Index, np.ndarray] | None = None, journal: bool = False,
              chooser: Callable[..., Pick | None] = choose) -> SweepSummary:
    """Solve the table's missing points in ``chooser`` order (:func:`choose`; to finish a table:
    :mod:`problems.gaits.table_complete`), ``workers`` at a time. ``solve(budget_s, point,
    warm) -> (row, payload)`` must be picklable (a ``functools.partial`` of a top-level
    function). A first SIGINT stops starting points
    and records the ones in flight; a second ends the workers (those points are not
    recorded). A point still running after :func:`hard_limit` of its budget is ended
    (with the other workers; their points are chosen again) and recorded as failed.
    ``prior``: payloads of an earlier table (other code or settings) at its solved points,
    each point's first warm start (a recomputation that starts at the old optima).
    ``journal``: ``solve`` also takes ``progress=PATH``, a file in a temporary directory
    (removed at the end) where it notes its steps (``table_journal``); a point ended
    by the hard limit gets that text in its evidence. Returns what was done (``run_sweep``'s)."""
    start = time.perf_counter()
    rows = store.rows()
    solved = {idx for idx in rows if store.has_payload(idx)}
    failed = {idx: (frozenset() if retry_all else tried_starts(grid, row))
              for idx, row in rows.items() if idx not in solved}
    exhausted = {idx: b for idx in failed if (b := ran_out_of(rows[idx], max_point_s)) is not None}
    skipped = len(rows)
    busy: set[Index] = set()
    counts = {"solved": 0, "failed": 0}
    stop = {"count": 0}

    def handle(signum: int, frame: Any) -> None:
        stop["count"] += 1
        if stop["count"] > 1:
            raise KeyboardInterrupt
        sys.stderr.write("\ninterrupted: finishing the points in flight, then stopping "
                         "(interrupt again to abandon them)\n")

    def record(pick: Pick, row: dict, payload, seconds: float) -> None:
        nonlocal store, rows
        row = {k: v for k, v in row.items() if k in store.fields}   # e.g. a crash's reason where none is kept
        old = rows.get(pick.index) if pick.retry else None
        notes = [n for n in (pick.note, old and f"earlier attempt: {old.get('evidence', '')}") if n]
        if notes and "evidence" in store.fields:
            row["evidence"] = " || ".join([row.get("evidence") or ""] + notes).lstrip(" |")
        if pick.retry:
            store = drop_row(store, pick.index)
        store.append(pick.index, row, payload, warm_from=pick.source, seconds=seconds)
        rows = store.rows()
        busy.discard(pick.index)
        exhausted.pop(pick.index, None)
        if payload is not None:
            solved.add(pick.index)
            failed.pop(pick.index, None)
            counts["solved"] += 1
        else:
            failed[pick.index] = failed.get(pick.index, frozenset()) | tried_starts(grid, rows[pick.index])
            if (budget := ran_out_of(rows[pick.index], max_point_s)) is not None:
                exhausted[pick.index] = budget
            counts["failed"] += 1
        print(f"[{time.strftime('%H:%M:%S')}] {grid.point(pick.index)} {row.get('status')} "
              f"in {seconds:.1f} s (budget {pick.budget_s:g} s{', retry' if pick.retry else ''})",
              file=sys.stderr, flush=True)

    journal_dir = tempfile.mkdtemp(prefix="gait-table-journal-") if journal else None

    def progress_path(idx: Index) -> str | None:
        return None if journal_dir is None else os.path.join(journal_dir, "_".join(map(str, idx)) + ".txt")

    def left_s(pick: Pick, t0: float) -> float:
        """Seconds until the point's hard limit (at most 1 s while its worker has not started it)."""
        began = started_at(progress_path(pick.index))
        if began is None:
            return min(1.0, t0 + hard_limit(pick.budget_s, hard_extra_s) + (journal_dir is not None) * STARTUP_S
                       - time.perf_counter())
        return hard_limit(pick.budget_s, hard_extra_s) - (time.time() - began)

    previous = signal.signal(signal.SIGINT, handle)
    pool = worker_pool(workers)
    pending: dict[Any, tuple[Pick, float]] = {}
    try:
        while True:
            while len(pending) < workers and not stop["count"]:
                pick = chooser(grid, solved, failed, busy, seed, max_point_s, near_failure_s, first_pass_s, exhausted,
                               frozenset(prior or ()))
                if pick is None:
                    break
                warm = store.payload(pick.source) if pick.source is not None else (prior or {}).get(pick.index)
                progress = progress_path(pick.index)
                for stale in (progress, f"{progress}{STARTED}") if progress is not None else ():
                    if os.path.exists(stale):
                        os.unlink(stale)           # an earlier attempt's journal and start
                future = submit(pool, _timed, solve, pick.budget_s, grid.point(pick.index), warm, progress)
                pending[future] = (pick, time.perf_counter())
                busy.add(pick.index)
                print(f"[{time.strftime('%H:%M:%S')}] start {grid.point(pick.index)} from "
                      f"{None if pick.source is None else grid.point(pick.source)} (budget {pick.budget_s:g} s"
                      f"{', retry' if pick.retry else ''})", file=sys.stderr, flush=True)
            if not pending:
                break
            left = [left_s(pick, t0) for pick, t0 in pending.values()]
            done = wait(list(pending), timeout=max(0.2, min(left)), return_when=FIRST_COMPLETED).done
            for future in done:
                pick, _ = pending.pop(future)
                record(pick, *future.result())
            now = time.perf_counter()
            overdue = [f for f, (pick, t0) in pending.items() if left_s(pick, t0) < 0]
            if overdue:
                end_workers(pool)
                for future, (pick, t0) in list(pending.items()):
                    if future in overdue:
                        limit = hard_limit(pick.budget_s, hard_extra_s)
                        noted = journal_text(progress_path(pick.index)) if journal_dir is not None else ""
                        record(pick, {"status": "failed",
                                      "reason": f"search stopped after {now - t0:.0f} s (limit {limit:.0f} s)",
                                      "evidence": f"stopped after {now - t0:.0f} s, over the hard limit {limit:.0f} s "
                                                  f"of its {pick.budget_s:g}-s budget " + (
                                                      f"(before it was ended: {noted})" if noted else
                                                      "(no candidate's result: the search was ended)")}, None, now - t0)
                    else:                          # lost with the workers: chosen again later
                        busy.discard(pick.index)
                        if (forget := getattr(chooser, "forget", None)) is not None:
                            forget(pick)           # a stage's chooser counts the pick as not made
                pending.clear()
                pool = worker_pool(workers)
    except KeyboardInterrupt:
        end_workers(pool)
        raise
    finally:
        signal.signal(signal.SIGINT, previous)
        if journal_dir is not None:
            shutil.rmtree(journal_dir, ignore_errors=True)
    pool.shutdown(wait=True)
    return SweepSummary(total=grid.size, skipped=skipped, solved=counts["solved"], failed=counts["failed"],
                        wall_seconds=time.perf_counter() - start, interrupted=stop["count"] > 0)
