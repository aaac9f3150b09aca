"""The touch retry stage of a gait table: ``python -m problems.gaits.table_touch DIR``.

A failed row whose knee-sequence candidate converged in IPOPT but whose transcription's
first state re-simulates with an error above ``judge.TRANSCRIPTION_TOL`` (and at most
``--max-transcription-error``: a graze of a knee limit leaves a small error, 1e-3-1e-2 on
the KW table; errors of order 1 are another orbit) is computed once more by the table's
own point search (``table_points.search_point``) with ``TableConfig.touch``: a candidate
that converges with such an error and whose exact flow strikes a free knee limit
mid-phase is re-solved with a touch of that limit there (``problems.gaits.touch``), and
kept only if it passes the same gates (IPOPT converged, re-simulation <= 1e-4, speed and
step length within 1e-3). The start is the row's own ``warm_from`` when that point was
solved before the stage, else the nearest solved point; the budget is the first-pass one.

The table keeps its settings columns; the stage adds the result column ``point_method``
(empty: the table's search; ``search+touch at gait code C``: this stage, at the gait code
commit C, ``table_version``), the candidates column names a touched winner
'SEQUENCE+touch', and the evidence says what the retry gave (with the earlier attempt's
evidence after it). A touched optimum's payload has the touch problem's layout, so the
report does not redraw it from the plain sequence's NLP.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import re
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Sequence

import numpy as np

from ocp.grid import Grid, Index
from ocp.sweep_store import SweepStore, parse_index
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail
from problems.gaits.judge import TRANSCRIPTION_TOL
from problems.gaits.stored import read_table, table_config
from problems.gaits.table import SEED, axis_values, solve_budgeted
from problems.gaits.table_complete import _fmt, nearest_solved
from problems.gaits.table_points import TableConfig, table_fields
from problems.gaits.table_schedule import FIRST_PASS_S, NEAR_FAILURE_S, Pick, _source_key, _steps, run_table
from problems.gaits.table_version import gait_code_version
from problems.gaits.walkers import KNEE_SEQUENCES, MODELS, walker_task

POINT_METHOD = "point_method"
"""The result column saying how a row was computed ('' = the table's own search)."""
TOUCH_METHOD = "search+touch"
MAX_TRANSCRIPTION_ERROR = 0.1
"""Default largest transcription error (rad, rad/s) of a converged candidate worth a touch retry."""
_CONVERGED = ("IPOPT Solve_Succeeded", "IPOPT Solved_To_Acceptable_Level")
_ERROR = re.compile(r"transcription re-simulates with error ([0-9.eE+-]+)")
INTERRUPTED = 130


def touch_candidates(row: Mapping[str, str], max_error: float = MAX_TRANSCRIPTION_ERROR) -> list[tuple[str, float]]:
    """(knee sequence, transcription error) of each candidate of a failed row's own latest
    attempt (its evidence before ' || ') that converged in IPOPT and failed its transcription
    gate with an error in (``TRANSCRIPTION_TOL``, ``max_error``]; [] for a solved row."""
    if row.get("status") == "solved":
        return []
    found = []
    for part in row.get("evidence", "").split(" || ")[0].split(" | "):
        match = _ERROR.search(part)
        if match and any(mark in part for mark in _CONVERGED) and "touch retry" not in part:
            error = float(match.group(1))
            # the part's knee sequence: its first word, or (session 11's ladder rows, 'then
            # SEQUENCE, converted from it at (...): SEQUENCE ladder ...') the first one named
            name = next((w.rstrip(",:") for w in part.split() if w.rstrip(",:") in KNEE_SEQUENCES), None)
            if name is not None and TRANSCRIPTION_TOL < error <= max_error:
                found.append((name, error))
    return found


class TouchRetry:
    """Chooser (``table_schedule.run_table``) that re-runs each row of ``rows`` with
    :func:`touch_candidates` once, nearest the seed first, warm from its own ``warm_from``
    if that is in ``sources`` (points solved before the stage: a touched optimum is no
    start for the plain sequence's NLP), else from the nearest point of ``sources``."""

    def __init__(self, rows: Mapping[Index, Mapping[str, str]], sources: frozenset[Index],
                 max_error: float = MAX_TRANSCRIPTION_ERROR):
        self.rows, self.sources = rows, sources
        self.sequences = {idx: min(found, key=lambda c: c[1])[0] for idx, row in rows.items()
                          if (found := touch_candidates(row, max_error))}
        """Grid index -> the knee sequence retried there (the eligible one with the least error)."""
        self.pending = set(self.sequences)

    def source(self, grid: Grid, idx: Index) -> Index | None:
        """The start of ``idx``'s retry: its own ``warm_from`` if solved before the stage, else
        the nearest such neighbour (``_source_key``), else the nearest such point; None if none."""
        own = parse_index(self.rows[idx].get("warm_from", ""))
        if own in self.sources:
            return own
        near = [nb for nb in grid.neighbours(idx) if nb in self.sources]
        return min(near, key=lambda nb: _source_key(idx, nb)) if near else nearest_solved(grid, idx, set(self.sources))

    def __call__(self, grid: Grid, solved: set[Index], failed: Mapping[Index, frozenset[Index]], busy: set[Index],
                 seed: Index, max_point_s: float, near_failure_s: float = NEAR_FAILURE_S,
                 first_pass_s: float = FIRST_PASS_S, exhausted: Mapping[Index, float] | None = None,
                 prior: frozenset[Index] = frozenset()) -> Pick | None:
        ready = sorted((_steps(idx, seed), idx) for idx in self.pending if idx not in busy and idx not in solved)
        for _, idx in ready:
            source = self.source(grid, idx)
            self.pending.discard(idx)
            if source is None:
                continue
            budget = min(max_point_s, first_pass_s)
            return Pick(idx, source, budget, True,
                        f"touch retry stage from ({_fmt(grid, source)}), budget {budget:g} s")
        return None


def with_method_column(path: Path, fields: Sequence[str]) -> None:
    """Insert the empty column ``point_method`` after the result ``fields`` of the table
    at ``path`` (atomic rewrite; nothing to do when it is there)."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    header = rows[0]
    if POINT_METHOD in header:
        return
    at = header.index(fields[-1]) + 1
    with atomic_path(path) as tmp:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            for k, row in enumerate(rows):
                writer.writerow(row[:at] + [POINT_METHOD if k == 0 else ""] + row[at:])


def stored_settings(path: Path, fields: Sequence[str], axes: Sequence[str]) -> dict[str, str]:
    """The settings cells of the table at ``path`` (the columns after the result fields and
    before the engine's), from its first row: the stage writes its rows with the same."""
    with open(path, newline="", encoding="utf-8") as fh:
        first = next(csv.DictReader(fh))
    known = set(axes) | set(fields) | {POINT_METHOD, *SweepStore.ENGINE_COLUMNS}
    return {name: value for name, value in first.items() if name not in known}


def solve_touch(config: TableConfig, version: str, sequences: Mapping[tuple[float, float, float], str],
                budget_s: float, point: dict[str, float], warm: np.ndarray | None,
                progress: str | None = None) -> tuple[dict, np.ndarray | None]:
    """The table's point search with the touch retry on, searching only the knee sequence
    ``sequences[(km/h, m, deg)]`` (the one that converged before) with the whole budget
    ``budget_s`` (s) at ``point`` (axis name -> value), warm from the neighbour's payload
    ``warm``, the journal at ``progress``; returns (row, payload or None), the row's
    ``point_method`` naming the stage and the gait code ``version``."""
    only = sequences[tuple(float(point[a]) for a in ("speed_kmh", "step_length_m", "slope_deg"))]
    row, payload = solve_budgeted(dataclasses.replace(config, touch=True, only=only), budget_s, point, warm, progress)
    row = dict(row)
    row[POINT_METHOD] = f"{TOUCH_METHOD} at gait code {version}"
    return row, payload


def stage_table(directory: Path, model: str, stage: str) -> Path:
    """A retry stage's ``DIR/table.csv`` of a walker with knees; a one-line error (exit 2) if
    the model has no knees or the table does not exist."""
    if not walker_task(model).has_knees:
        fail(f"the {stage} retry is for a walker with knees, not {model}")
    path = directory / "table.csv"
    if not path.is_file():
        fail(f"{path} does not exist")
    return path


def stage_store(path: Path, model: str) -> tuple[Grid, tuple[str, ...], TableConfig, SweepStore]:
    """The table's grid, fields, settings and store (with the ``point_method`` column added
    if it lacks one); a table that does not read is a one-line error (exit 2)."""
    walker = walker_task(model)
    grid = Grid(tuple((name, axis_values(spec)) for name, spec in walker.table_axes.items()))
    fields = table_fields(walker)
    try:
        config = table_config(read_table(path), model)
        with_method_column(path, fields)
        store = SweepStore(path, grid, fields + (POINT_METHOD,), settings=stored_settings(path, fields, grid.names))
    except (ValueError, KeyError, StopIteration) as exc:
        fail(f"{path}: {exc}")
    return grid, fields, config, store


def stage_seed(grid: Grid) -> Index:
    """The grid point nearest the table's seed request (where a table run starts)."""
    return grid.index({k: min(v, key=lambda x: abs(x - SEED[k])) for k, v in grid.axes})


def solved_in(path: Path, grid: Grid, fields: Sequence[str]) -> int:
    """Rows of the table at ``path`` solved (with a stored optimum), read afresh."""
    store = SweepStore(path, grid, tuple(fields) + (POINT_METHOD,), settings=stored_settings(path, fields, grid.names))
    return sum(store.has_payload(i) for i in store.done())


def parser() -> Parser:
    """The stage's command line (bad input: one line, exit 2)."""
    p = Parser(prog="python -m problems.gaits.table_touch", description=__doc__.split("\n\n")[1])
    p.add_argument("directory", type=Path, help="table directory (its table.csv and table.warm/)")
    p.add_argument("--model", choices=MODELS, default="kneed", help="walker model of the table (default kneed)")
    p.add_argument("--max-transcription-error", type=float, default=MAX_TRANSCRIPTION_ERROR,
                   help=f"largest transcription error of a converged candidate to retry (default {MAX_TRANSCRIPTION_ERROR:g})")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the stage on ``DIR/table.csv`` in place (rows appended as they finish; Ctrl-C
    stops after the points in flight, exit 130); exit 0 when done."""
    start = time.perf_counter()
    args = parser().parse_args(argv)
    path = stage_table(args.directory, args.model, "touch")
    if not args.max_transcription_error > TRANSCRIPTION_TOL:
        fail(f"--max-transcription-error must exceed {TRANSCRIPTION_TOL:g}, got {args.max_transcription_error}")
    if args.workers < 1:
        fail(f"--workers must be >= 1, got {args.workers}")
    grid, fields, config, store = stage_store(path, args.model)
    rows = store.rows()
    sources = frozenset(i for i in rows if store.has_payload(i))
    chooser = TouchRetry(rows, sources, args.max_transcription_error)
    print(f"touch retry stage: {len(chooser.pending)} failed rows to retry, {len(sources)} solved of {grid.size}",
          file=sys.stderr)
    seed = stage_seed(grid)
    sequences = {tuple(float(v) for v in grid.point(idx).values()): seq for idx, seq in chooser.sequences.items()}
    solve = functools.partial(solve_touch, config, gait_code_version(), sequences)
    try:
        summary = run_table(grid, solve, store, seed, config.max_point_s, workers=args.workers, journal=True,
                            chooser=chooser)
    except KeyboardInterrupt:
        return INTERRUPTED
    solved = solved_in(path, grid, fields)
    print(f"touch retry stage: retried {summary.computed}, solved {summary.solved}; table solved {len(sources)} -> "
          f"{solved} of {grid.size} in {time.perf_counter() - start:.1f} s")
    return INTERRUPTED if summary.interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
