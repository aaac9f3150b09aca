"""The resumable store of a sweep: a CSV file with one row per finished point, appended
(flush + fsync) as each point finishes, and a directory of ``.npy`` warm-start payloads (no
pickle). On open it reads what is there, so an interrupted sweep resumes where it stopped;
a sweep's settings (how its points are computed) are recorded in every row, and opening a
store with other settings raises :class:`SettingsMismatch` instead of mixing results.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocp.grid import Grid, Index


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


def payload_name(point: Mapping[str, float]) -> str:
    """File name of a point's payload: a hash of its axis names and values (in axis order)."""
    key = json.dumps([[n, repr(float(v))] for n, v in point.items()])
    return hashlib.sha1(key.encode()).hexdigest()[:20] + ".npy"


def load_payload(path: str | os.PathLike[str]) -> np.ndarray:
    """Read and validate one payload file: a 1-D float array with finite or NaN entries
    (NaN may mark an absent block); raises ValueError naming the file otherwise."""
    try:
        payload = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"{path}: unreadable payload ({exc})") from None
    if payload.ndim != 1 or payload.dtype.kind != "f" or np.isinf(payload).any():
        raise ValueError(f"{path}: a payload must be a 1-D float array without inf, got "
                         f"{payload.dtype} {payload.shape}")
    return payload


class SettingsMismatch(ValueError):
    """Raised when a store holds points computed with other settings than asked for."""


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

    ``settings`` (name -> scalar or string) describe how every point is computed (method,
    resolution, tolerances, code version ...): they get columns of their own after the
    fields, are written into every row, and on open every stored row of this grid must
    hold the same values, else :class:`SettingsMismatch` (a ValueError whose one-line
    message names the first differing setting) is raised: a resume never mixes points
    computed in different ways.

    Warm-start payloads (1-D float arrays, e.g. an NLP iterate) go to ``<stem>.warm/`` as
    one ``.npy`` file per point, named by a hash of the point's axis values (so they
    survive editing or growing the grid, and deleting a row to recompute a point). A
    point is *successful* when it has a payload; failed points have none.

    Robust to interruption: the payload is written first (temporary file, fsync, atomic
    rename), then the CSV row is appended with flush + fsync. On open, existing rows are
    read and a truncated last line (a crash mid-write) is dropped and cut from the file;
    rows whose axis values are not on ``grid`` are kept in the file but ignored. Payloads
    are validated when the store is opened (a 1-D float array, see :func:`load_payload`);
    leftover temporary files of a payload write that was killed are removed. The header is
    fixed when the file is created; opening it with different columns raises ValueError.
    One writer at a time: two sweeps must not share a store.
    """

    ENGINE_COLUMNS: tuple[str, ...] = ("warm_from", "seconds")

    def __init__(self, path: str | os.PathLike[str], grid: Grid, fields: Sequence[str],
                 settings: Mapping[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.grid = grid
        fields = tuple(fields)
        if "status" not in fields:
            fields = ("status",) + fields
        self.fields = fields
        self.settings = {name: _cell(name, value) for name, value in (settings or {}).items()}
        self.columns = grid.names + fields + tuple(self.settings) + self.ENGINE_COLUMNS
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
            self._check_settings(number, row)
            self._rows[idx] = row
        self._check_payloads()

    def _check_settings(self, number: int, row: Mapping[str, str]) -> None:
        for name, want in self.settings.items():
            if row[name] != want:
                raise SettingsMismatch(
                    f"{self.path}:{number}: point computed with {name}={row[name] or '(empty)'}, "
                    f"this run asks for {name}={want}")

    def _check_payloads(self) -> None:
        if not self.payload_dir.is_dir():
            return
        for leftover in self.payload_dir.glob("*.tmp"):
            leftover.unlink()                      # a payload write killed before its rename
        for idx in self._rows:
            target = self._payload_path(idx)
            if target.exists():
                load_payload(target)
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
        return self.payload_dir / payload_name(self.grid.point(idx))

    def has_payload(self, idx: Sequence[int]) -> bool:
        """True when a finished point has a warm-start payload (it was solved successfully)."""
        idx = self.grid._check(idx)
        return idx in self._rows and self._payload_path(idx).exists()

    def payload(self, idx: Sequence[int]) -> np.ndarray | None:
        """The warm-start payload of a finished point, or None (failed, or not finished)."""
        if not self.has_payload(idx):
            return None
        return load_payload(self._payload_path(tuple(idx)))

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
        cells.update(self.settings)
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
