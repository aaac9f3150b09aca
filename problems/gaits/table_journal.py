"""A table point's journal: the worker notes each step of a point's search (every
candidate knee sequence's start, then what it gave) in a small text file, and the
scheduler (:mod:`problems.gaits.table_schedule`) reads it when it has to end the worker at
the hard limit, so that the failed row still says which sequences and starts were tried
and which one was in flight. Why: on the KW table committed at 5858334, 9 of the 33 failed
rows were ended by the hard limit and carry no candidate's evidence (issue 16 item 2)."""

from __future__ import annotations

import os
import time
import traceback
from pathlib import Path
from typing import Callable


def journal_writer(path: str | os.PathLike[str]) -> Callable[[str], None]:
    """A function that appends one line of text to ``path``, opened and closed each time
    so that a line is on disk even if the process is killed right after."""
    def note(text: str) -> None:
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(" ".join(text.splitlines()) + "\n")
    return note


def journal_text(path: str | os.PathLike[str] | None) -> str:
    """The journal at ``path`` as one evidence cell ('line | line'; empty if there is none)."""
    if path is None:
        return ""
    try:
        with open(path, encoding="utf-8") as fh:
            return " | ".join(line.strip() for line in fh if line.strip())
    except FileNotFoundError:
        return ""


def crash_row(exc: BaseException, progress: str | os.PathLike[str] | None = None) -> dict[str, str]:
    """The row of a point whose search raised ``exc``: status 'error: TYPE: MESSAGE', the
    reason with where it was raised (file:line of the innermost frame) and, as evidence, the
    journal up to the crash (which sequences were started and what each gave). Why: on the
    KW table completed in session 9 one search ended in a ZeroDivisionError whose row had
    neither (the journal was not read for a crash)."""
    text = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" at {Path(frames[-1].filename).name}:{frames[-1].lineno}" if frames else ""
    noted = journal_text(progress)
    return {"status": f"error: {text}", "reason": f"search crashed{where}: {text}",
            "evidence": f"search crashed{where}" + (f" (before it: {noted})" if noted else " (nothing noted before it)")}


STARTED = ".started"
"""Suffix of the marker file a worker writes when it starts a point (next to its journal)."""


def mark_started(path: str | os.PathLike[str]) -> None:
    """Note in ``path`` + ``STARTED`` the wall-clock time (s, ``time.time``) at which the
    worker began the point: the scheduler's hard limit counts from it, not from the
    submission (a spawned worker first imports the package: seconds under load)."""
    with open(f"{os.fspath(path)}{STARTED}", "w", encoding="utf-8") as fh:
        fh.write(repr(time.time()))


def started_at(path: str | os.PathLike[str] | None) -> float | None:
    """The time :func:`mark_started` noted for ``path``, or None (not started, no journal)."""
    if path is None:
        return None
    try:
        with open(f"{os.fspath(path)}{STARTED}", encoding="utf-8") as fh:
            return float(fh.read())
    except (FileNotFoundError, ValueError):
        return None
