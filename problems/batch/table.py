"""The batch's status table ``DIR/status.csv``: one row per finished clip, appended as it
finishes, read back on start to resume.

Columns (:data:`FIELDS`): ``task``, ``clip`` (the input path as matched), ``status``
(solved / failed / refused / error, :mod:`problems.batch.tasks`), ``reason`` (one line,
empty when solved), ``metric`` (the task's headline number, its label in
``problems.batch.tasks.TASKS``), ``seconds`` (wall time of the clip in its worker),
``output`` (the clip's output file relative to DIR, empty when none) and ``finished_utc``.

Each row is written with one ``write`` of a complete line, then flushed and fsync'ed, so
after a crash the file holds whole rows plus, at worst, a torn last line; :meth:`open`
drops such a line (the clip it described is then run again). A clip with a row is
finished whatever its status; with ``retry_failed`` the clips whose latest row is not
``solved`` count as unfinished, and their new row is appended (the latest row wins).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path

FIELDS = ("task", "clip", "status", "reason", "metric", "seconds", "output", "finished_utc")
HEADER = ",".join(FIELDS) + "\n"


class TableError(ValueError):
    """A status table that cannot be resumed (one-line message)."""


@dataclass(frozen=True)
class Row:
    """One finished clip (see the module docstring for the fields)."""

    task: str
    clip: str
    status: str
    reason: str
    metric: float
    seconds: float
    output: str
    finished_utc: str

    def line(self) -> str:
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerow(
            [self.task, self.clip, self.status, self.reason, _number(self.metric), f"{self.seconds:.3f}",
             self.output, self.finished_utc])
        return buffer.getvalue()


def _number(x: float) -> str:
    return "" if not math.isfinite(x) else repr(float(x))


class StatusTable:
    """Append-only CSV of finished clips; :meth:`open` reads what is there."""

    def __init__(self, path: Path, rows: list[Row]) -> None:
        self.path = path
        self.rows = rows

    @classmethod
    def open(cls, path: str | os.PathLike[str], task: str) -> "StatusTable":
        """Open (creating with the header) ``path``; a torn last line is cut off; rows of
        another task or another header are a :class:`TableError`."""
        path = Path(path)
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "w", newline="") as f:
                f.write(HEADER)
                f.flush()
                os.fsync(f.fileno())
            return cls(path, [])
        data = path.read_bytes()
        if not data.endswith(b"\n"):
            cut = data.rfind(b"\n") + 1
            with open(path, "r+b") as f:
                f.truncate(cut)
                f.flush()
                os.fsync(f.fileno())
            data = data[:cut]
        text = data.decode("utf-8", "replace")
        if not text:
            path.write_text(HEADER)
            return cls(path, [])
        if not text.startswith(HEADER):
            raise TableError(f"{path}: not a batch status table (expected the header {HEADER.strip()!r})")
        rows = []
        for k, fields in enumerate(csv.reader(io.StringIO(text[len(HEADER):]))):
            if len(fields) != len(FIELDS):
                raise TableError(f"{path}: row {k + 2} has {len(fields)} fields, expected {len(FIELDS)}")
            row = Row(fields[0], fields[1], fields[2], fields[3], float(fields[4] or "nan"),
                      float(fields[5] or "nan"), fields[6], fields[7])
            if row.task != task:
                raise TableError(f"{path}: holds a {row.task!r} batch, not {task!r}; use another --out")
            rows.append(row)
        return cls(path, rows)

    def latest(self) -> dict[str, Row]:
        """Clip -> its latest row."""
        return {row.clip: row for row in self.rows}

    def finished(self, retry_failed: bool = False) -> set[str]:
        """Clips that a rerun skips."""
        latest = self.latest()
        return {c for c, r in latest.items() if not retry_failed or r.status == "solved"}

    def append(self, row: Row) -> None:
        """Append one complete line, flushed and fsync'ed before returning."""
        with open(self.path, "a", newline="") as f:
            f.write(row.line())
            f.flush()
            os.fsync(f.fileno())
        self.rows.append(row)
