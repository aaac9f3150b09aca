"""Parameter sweeps for gait tables: a grid, a continuation order, a resumable store, workers.

A sweep solves one expensive problem per point of a rectangular grid of named parameters
(e.g. speed x step length x slope). Three pieces of data, each usable alone:

* ``Grid``: named axes of finite, strictly monotonic values; points, indices, neighbours.
* ``continuation_order``: breadth-first from a seed point, so every point after the first
  has a parent that is a grid neighbour solved before it; its solution is the warm start.
* ``SweepStore``: a CSV file with one row per finished point, appended (flush + fsync) as
  each point finishes, and a directory of ``.npy`` warm-start payloads (no pickle). On
  open it reads what is there, so an interrupted sweep resumes where it stopped.

``run_sweep`` ties them together: it skips finished points, submits a point only once its
parent has finished, passes the parent's payload as the warm start, and runs the solves
in-process (``workers=1``), in spawned processes, or on a Dask cluster.

Model-agnostic: nothing here knows about walkers or NLPs. A solve is any top-level
(picklable) callable ``solve_point(point, warm) -> (row, payload)``.
"""

from __future__ import annotations

import csv
import hashlib
import heapq
import io
import json
import math
import multiprocessing
import os
import pickle
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as _wait_futures
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

Index = tuple[int, ...]
Point = dict[str, float]
SolvePoint = Callable[[Point, np.ndarray | None], tuple[Mapping[str, Any], np.ndarray | None]]

_MATCH_RTOL = 1e-9
_MATCH_ATOL = 1e-12
_STATUS_CHARS = 300


# --------------------------------------------------------------------------------------
# Grid
# --------------------------------------------------------------------------------------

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


# --------------------------------------------------------------------------------------
# Store
# --------------------------------------------------------------------------------------

def _cell(name: str, value: Any) -> str:
    """One CSV cell: floats by repr (exact round trip), strings on one line, None empty."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    elif isinstance(value, np.generic):
        value = value.item()
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return " ".join(value.splitlines())
    raise TypeError(f"result field {name!r} must be a scalar or a string, got {type(value).__name__}")


def _format_index(idx: Index | None) -> str:
    return "" if idx is None else ";".join(str(i) for i in idx)


def parse_index(text: str) -> Index | None:
    """Inverse of the ``warm_from`` cell format: ``"3;4"`` -> ``(3, 4)``, ``""`` -> None."""
    return None if not text else tuple(int(i) for i in text.split(";"))


class SweepStore:
    """Results of a sweep on disk, appended to as each point finishes.

    ``path`` is a CSV file with the header ``axis names..., fields..., warm_from, seconds``:
    one row per finished point, whatever its status. ``fields`` are the result columns
    the caller's ``solve_point`` returns (a flat dict of scalars and strings); ``status``
    is always one of them (first, unless the caller places it). ``warm_from`` is the grid
    index (``"i;j"``) whose payload warm-started the point (empty: cold start) and
    ``seconds`` the solve's wall time. Floats are written by ``repr``, so they read back
    exactly.

    Warm-start payloads (1-D float arrays, e.g. an NLP iterate) go to ``<stem>.warm/`` as
    one ``.npy`` file per point, named by a hash of the point's axis values (so they
    survive editing or growing the grid, and deleting a row to recompute a point). A
    point is *successful* when it has a payload; failed points have none.

    Robust to interruption: the payload is written first (temporary file, fsync, atomic
    rename), then the CSV row is appended with flush + fsync. On open, existing rows are
    read and a truncated last line (a crash mid-write) is dropped and cut from the file;
    rows whose axis values are not on ``grid`` are kept in the file but ignored. The
    header is fixed when the file is created; opening it with different columns raises
    ValueError. One writer at a time: two sweeps must not share a store.
    """

    ENGINE_COLUMNS: tuple[str, ...] = ("warm_from", "seconds")

    def __init__(self, path: str | os.PathLike[str], grid: Grid, fields: Sequence[str]) -> None:
        self.path = Path(path)
        self.grid = grid
        fields = tuple(fields)
        if "status" not in fields:
            fields = ("status",) + fields
        self.fields = fields
        self.columns = grid.names + fields + self.ENGINE_COLUMNS
        duplicated = sorted({c for c in self.columns if self.columns.count(c) > 1})
        if duplicated:
            raise ValueError(f"column names used twice (axes, fields, engine columns): {duplicated}")
        if self.path.suffix == ".warm":
            raise ValueError(f"{self.path}: the suffix .warm is reserved for the payload directory")
        self.payload_dir = self.path.with_suffix(".warm")
        self._rows: dict[Index, dict[str, str]] = {}
        self._load()

    # -- reading -----------------------------------------------------------------------
    def _load(self) -> None:
        header = self._line(self.columns)
        if not self.path.exists() or self.path.stat().st_size == 0:
            self._write_new(header)
            return
        data = self.path.read_bytes()
        lines = data.splitlines(keepends=True)
        if not lines[0].endswith(b"\n"):          # crashed while writing the header
            self._write_new(header)
            return
        found = next(csv.reader([lines[0].decode("utf-8").rstrip("\r\n")]))
        if tuple(found) != self.columns:
            raise ValueError(
                f"{self.path} has the header {found}, but this sweep writes {list(self.columns)}; "
                "use another file or the same grid axes and result fields")
        offset = len(lines[0])
        for number, raw in enumerate(lines[1:], start=2):
            if not raw.endswith(b"\n"):            # truncated last line: drop it
                with open(self.path, "r+b") as fh:
                    fh.truncate(offset)
                    fh.flush()
                    os.fsync(fh.fileno())
                break
            offset += len(raw)
            cells = next(csv.reader([raw.decode("utf-8").rstrip("\r\n")]), [])
            if len(cells) != len(self.columns):
                raise ValueError(f"{self.path}:{number}: expected {len(self.columns)} cells, got {len(cells)}")
            row = dict(zip(self.columns, cells))
            try:
                idx = self.grid.index({n: float(row[n]) for n in self.grid.names})
            except ValueError:
                continue                           # a point of another grid: keep, ignore
            self._rows[idx] = row

    def _write_new(self, header: str) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "w", encoding="utf-8", newline="") as fh:
            fh.write(header)
            fh.flush()
            os.fsync(fh.fileno())

    @staticmethod
    def _line(cells: Iterable[str]) -> str:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(list(cells))
        return buf.getvalue()

    def done(self) -> frozenset[Index]:
        """Grid indices with a row in the store, whatever their status."""
        return frozenset(self._rows)

    def rows(self) -> dict[Index, dict[str, str]]:
        """The stored rows of this grid's points, as strings exactly as in the CSV file."""
        return {idx: dict(row) for idx, row in self._rows.items()}

    def _payload_path(self, idx: Index) -> Path:
        key = json.dumps([[n, repr(v)] for n, v in self.grid.point(idx).items()])
        return self.payload_dir / (hashlib.sha1(key.encode()).hexdigest()[:20] + ".npy")

    def has_payload(self, idx: Sequence[int]) -> bool:
        """True when a finished point has a warm-start payload (it was solved successfully)."""
        idx = self.grid._check(idx)
        return idx in self._rows and self._payload_path(idx).exists()

    def payload(self, idx: Sequence[int]) -> np.ndarray | None:
        """The warm-start payload of a finished point, or None (failed, or not finished)."""
        if not self.has_payload(idx):
            return None
        return np.load(self._payload_path(tuple(idx)), allow_pickle=False)

    # -- writing -----------------------------------------------------------------------
    def append(self, idx: Sequence[int], row: Mapping[str, Any], payload: np.ndarray | None,
               warm_from: Sequence[int] | None = None, seconds: float | None = None) -> None:
        """Record one finished point: payload first (atomic), then the CSV row (fsync'ed).

        Raises ValueError for a point already stored, for result keys that are not
        ``fields`` or for a row without ``status``; missing fields are left empty.
        """
        idx = self.grid._check(idx)
        if idx in self._rows:
            raise ValueError(f"point {self.grid.point(idx)} is already in {self.path}")
        unknown = sorted(set(row) - set(self.fields))
        if unknown:
            raise ValueError(f"result keys {unknown} are not among the store's fields {list(self.fields)}")
        if "status" not in row:
            raise ValueError(f"the result row of {self.grid.point(idx)} has no 'status'")
        cells = {n: repr(v) for n, v in self.grid.point(idx).items()}
        cells.update({f: _cell(f, row.get(f)) for f in self.fields})
        cells["warm_from"] = _format_index(None if warm_from is None else tuple(warm_from))
        cells["seconds"] = "" if seconds is None else repr(round(float(seconds), 6))
        target = self._payload_path(idx)
        if payload is not None:
            self._save_payload(target, np.asarray(payload, dtype=float))
        elif target.exists():
            target.unlink()                        # a stale payload of a deleted row
        with open(self.path, "a", encoding="utf-8", newline="") as fh:
            fh.write(self._line(cells[c] for c in self.columns))
            fh.flush()
            os.fsync(fh.fileno())
        self._rows[idx] = cells

    def _save_payload(self, target: Path, payload: np.ndarray) -> None:
        if payload.ndim != 1:
            raise ValueError(f"a warm-start payload must be 1-D, got shape {payload.shape}")
        self.payload_dir.mkdir(parents=True, exist_ok=True)
        tmp = target.with_suffix(".tmp")
        with open(tmp, "wb") as fh:
            np.save(fh, payload, allow_pickle=False)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SweepSummary:
    """What a ``run_sweep`` call did: ``skipped`` were already stored; ``solved`` returned
    a payload, ``failed`` did not (including points whose solve raised)."""

    total: int
    skipped: int
    solved: int
    failed: int
    wall_seconds: float

    @property
    def computed(self) -> int:
        return self.solved + self.failed

    @property
    def points_per_second(self) -> float:
        return self.computed / self.wall_seconds if self.wall_seconds > 0 else 0.0


def _one_line(exc: BaseException) -> str:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= _STATUS_CHARS else text[:_STATUS_CHARS - 3] + "..."


def _solve_one(solve_point: SolvePoint, point: Point, warm: np.ndarray | None
               ) -> tuple[dict[str, Any], np.ndarray | None, float]:
    """Run one solve (in a worker): an exception becomes the status ``error: <message>``."""
    start = time.perf_counter()
    try:
        row, payload = solve_point(dict(point), None if warm is None else np.array(warm, dtype=float))
        row = dict(row)
        if payload is not None:
            payload = np.array(payload, dtype=float)
            if payload.ndim != 1:
                raise ValueError(f"solve_point returned a payload of shape {payload.shape}, not 1-D")
    except Exception as exc:                       # a failed solve is data, not a crash
        row, payload = {"status": "error: " + _one_line(exc)}, None
    return row, payload, time.perf_counter() - start


class _Backend(Protocol):
    capacity: int

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any: ...
    def wait_any(self, futures: list[Any]) -> Iterable[Any]: ...
    def close(self) -> None: ...


class _InlineBackend:
    """``workers=1``: solve in this process, at submission (debuggable, no pickling)."""

    def __init__(self) -> None:
        self.capacity = 1

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        future: Future = Future()
        future.set_result(fn(*args))
        return future

    def wait_any(self, futures: list[Any]) -> Iterable[Any]:
        return futures

    def close(self) -> None:
        pass


class _PoolBackend:
    """Local processes started by "spawn": CasADi/IPOPT threads do not survive a fork."""

    def __init__(self, workers: int) -> None:
        self.capacity = workers
        self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        return self._pool.submit(fn, *args)

    def wait_any(self, futures: list[Any]) -> Iterable[Any]:
        return _wait_futures(futures, return_when=FIRST_COMPLETED).done

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class _DaskBackend:
    """A Dask cluster: ``Client(address).submit``; capacity = its threads unless given."""

    def __init__(self, address: str, workers: int | None) -> None:
        try:
            from dask.distributed import Client, wait
        except ImportError as exc:
            raise RuntimeError(
                f'scheduler={address!r} needs Dask: pip install "dask[distributed]"') from exc
        self._client = Client(address)
        self._wait = wait
        threads = sum(self._client.nthreads().values())
        self.capacity = workers if workers is not None else max(1, threads)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self._client.submit(fn, *args, pure=False)

    def wait_any(self, futures: list[Any]) -> Iterable[Any]:
        return self._wait(futures, return_when="FIRST_COMPLETED").done

    def close(self) -> None:
        self._client.close()


class _Progress:
    """A one-line progress bar on stderr, rewritten in place with a carriage return."""

    def __init__(self, total: int, skipped: int, enabled: bool) -> None:
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.start = time.perf_counter()
        self.last = -math.inf
        self.width = 0

    def update(self, solved: int, failed: int, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self.last < 0.1):
            return
        self.last = now
        done = self.skipped + solved + failed
        computed = solved + failed
        rate = computed / (now - self.start) if now > self.start else 0.0
        remaining = self.total - done
        eta = _clock(remaining / rate) if rate > 0 else "?"
        filled = int(20 * done / self.total) if self.total else 20
        line = (f"sweep [{'#' * filled}{'.' * (20 - filled)}] {done}/{self.total}  "
                f"solved {solved}  failed {failed}  skipped {self.skipped}  "
                f"{rate:.2f} pt/s  ETA {eta}")
        sys.stderr.write("\r" + line.ljust(self.width))
        sys.stderr.flush()
        self.width = len(line)

    def close(self, solved: int, failed: int) -> None:
        if self.enabled:
            self.update(solved, failed, force=True)
            sys.stderr.write("\n")
            sys.stderr.flush()


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def _warm_source(idx: Index, parent: Index | None, ok: set[Index], grid: Grid,
                 rank: Mapping[Index, int]) -> Index | None:
    """Parent if it succeeded, else the earliest-ordered successful neighbour, else None."""
    if parent is not None and parent in ok:
        return parent
    candidates = [nb for nb in grid.neighbours(idx) if nb in ok]
    return min(candidates, key=rank.__getitem__) if candidates else None


def run_sweep(grid: Grid, solve_point: SolvePoint, store: SweepStore, workers: int | None = None,
              seed_index: Sequence[int] | None = None, progress: bool = True,
              scheduler: str | None = None) -> SweepSummary:
    """Solve every grid point not yet in ``store``, by continuation, and record each one.

    ``solve_point(point, warm) -> (row, payload)``: ``point`` is ``{axis: value}``,
    ``warm`` the payload of an already-solved neighbour (or None); ``row`` is a flat dict
    of the store's fields, including ``status``; ``payload`` a 1-D float array for warm
    starts, or None when the point failed. It must be a top-level function (or a
    ``functools.partial`` of one) so that worker processes can unpickle it; scripts that
    call run_sweep with workers > 1 need the ``if __name__ == "__main__":`` guard.

    Order: ``continuation_order(grid, seed_index)``. A point is submitted only when its
    parent has finished (in this run or a previous one); it is warm-started from the
    parent's payload, or, if the parent failed, from the earliest-ordered successful
    neighbour that has finished, else cold. Finished points (any status) are skipped,
    so rerunning after an interruption computes only the missing points; failed points
    are not retried (delete their rows to retry them).

    Where: ``workers=1`` solves in this process; ``workers > 1`` (default
    ``os.cpu_count()``) in that many spawned processes (one solve per process at a time:
    CasADi and IPOPT are not fork-safe); ``scheduler="tcp://host:port"`` on a Dask
    cluster (``workers`` then caps the solves in flight, default: the cluster's threads).

    An exception raised by ``solve_point`` is recorded as the status ``"error: <message>"``
    and the sweep goes on. Anything else (KeyboardInterrupt, a dead worker process, an
    unpicklable ``solve_point``, a row with unknown keys) stops the sweep; points in flight
    are not recorded and are solved again on the next run.
    """
    if store.grid != grid:
        raise ValueError("the store was opened for a different grid")
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    start = time.perf_counter()
    order = continuation_order(grid, seed_index)
    rank = {idx: k for k, (idx, _) in enumerate(order)}
    parent_of = dict(order)
    finished = set(store.done())
    ok = {idx for idx in finished if store.has_payload(idx)}
    todo = [idx for idx, _ in order if idx not in finished]

    ready: list[tuple[int, Index]] = []
    waiting: dict[Index, list[Index]] = {}
    for idx in todo:
        parent = parent_of[idx]
        if parent is None or parent in finished:
            heapq.heappush(ready, (rank[idx], idx))
        else:
            waiting.setdefault(parent, []).append(idx)

    solved = failed = 0
    bar = _Progress(grid.size, len(finished), progress)
    if todo:
        backend = _make_backend(solve_point, workers, scheduler, len(todo))
        pending: dict[Any, tuple[Index, Index | None]] = {}
        try:
            bar.update(0, 0, force=True)
            while ready or pending:
                while ready and len(pending) < backend.capacity:
                    _, idx = heapq.heappop(ready)
                    source = _warm_source(idx, parent_of[idx], ok, grid, rank)
                    warm = None if source is None else store.payload(source)
                    future = backend.submit(_solve_one, solve_point, grid.point(idx), warm)
                    pending[future] = (idx, source)
                for future in sorted(backend.wait_any(list(pending)), key=lambda f: rank[pending[f][0]]):
                    idx, source = pending.pop(future)
                    row, payload, seconds = future.result()
                    store.append(idx, row, payload, warm_from=source, seconds=seconds)
                    finished.add(idx)
                    if payload is not None:
                        ok.add(idx)
                        solved += 1
                    else:
                        failed += 1
                    for child in waiting.pop(idx, ()):
                        heapq.heappush(ready, (rank[child], child))
                    bar.update(solved, failed)
        finally:
            backend.close()
            bar.close(solved, failed)
    return SweepSummary(total=grid.size, skipped=grid.size - len(todo), solved=solved,
                        failed=failed, wall_seconds=time.perf_counter() - start)


def _make_backend(solve_point: SolvePoint, workers: int | None, scheduler: str | None,
                  n_todo: int) -> _Backend:
    if scheduler is not None:
        return _DaskBackend(scheduler, workers)
    n = min(workers or os.cpu_count() or 1, n_todo)
    if n == 1:
        return _InlineBackend()
    try:
        pickle.dumps(solve_point)
    except Exception as exc:                       # fail before starting any process
        raise TypeError("solve_point must be picklable for workers > 1 (a top-level function "
                        f"or a functools.partial of one): {_one_line(exc)}") from exc
    return _PoolBackend(n)
