"""Which corpus cases one evaluation job runs, and how two jobs share one output directory
(:mod:`problems.smooth.evaluation`).

A *case* is one corpus clip (a clean clip and a variant, e.g. ``deepmimic_walk-global``);
its rows go to one file, ``clips/<case>.json``. The 8-case corpus does not fit one 20-min
job slot with the smoother, so an evaluation can be split:

* ``--only CASES``: exactly these cases (comma-separated corpus names), in this order;
* ``--part k/n``: of the cases chosen, those at positions k, k + n, k + 2n, ... (1-based),
  so n jobs with parts 1/n .. n/n cover every case once;
* claims: a job about to compute a case creates ``clips/<case>.claim`` (exclusively, with
  its host and process id) and removes it when the case is done; a second job on the same
  ``--out`` skips a case claimed by a live process, so two jobs may also walk the *same*
  list (e.g. one in order, one with ``--reverse``) without computing a case twice. A claim
  whose process is gone (a job stopped by its time limit) is stale and is taken over.
"""

from __future__ import annotations

import json
import math
import os
import socket
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Sequence, TypeVar

from problems.common.atomic import atomic_path

T = TypeVar("T")
CLAIM_SUFFIX = ".claim"
CLIP_DIR = "clips"
"""The per-case files' directory under an evaluation's output directory."""


def parse_part(text: str) -> tuple[int, int]:
    """``"k/n"`` -> (k, n) with 1 <= k <= n; ValueError otherwise."""
    k, sep, n = text.partition("/")
    try:
        part, parts = int(k), int(n)
    except ValueError:
        raise ValueError(f"--part must be k/n with integers, got {text!r}") from None
    if not sep or parts < 1 or not 1 <= part <= parts:
        raise ValueError(f"--part must be k/n with 1 <= k <= n, got {text!r}")
    return part, parts


def take_part(items: Sequence[T], part: int, parts: int) -> list[T]:
    """Items at 1-based positions part, part + parts, ... (round robin)."""
    return [x for i, x in enumerate(items) if i % parts == part - 1]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def claim_owner(path: Path) -> str | None:
    """``host:pid`` of the live process holding the claim ``path``, or None (no claim, an
    unreadable one, or its process gone on this host)."""
    try:
        host, _, pid = path.read_text().strip().partition(":")
        pid_number = int(pid)
    except (OSError, ValueError):
        return None
    if host == socket.gethostname() and not _alive(pid_number):
        return None
    return f"{host}:{pid_number}"


@contextmanager
def claim(directory: Path, case: str) -> Iterator[bool]:
    """Claim ``case`` in ``directory`` for this process: yields True when claimed (the
    claim is removed on exit, also on an exception), False when a live process holds it.
    A stale claim (its process gone) is replaced."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{case}{CLAIM_SUFFIX}"
    me = f"{socket.gethostname()}:{os.getpid()}"
    for _ in range(2):
        try:
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            if claim_owner(path) is not None:
                yield False
                return
            path.unlink(missing_ok=True)          # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as f:
            f.write(me + "\n")
        try:
            yield True
        finally:
            path.unlink(missing_ok=True)
        return
    yield False


def to_json(value):
    """``value`` with non-finite floats as None (strict JSON), through dicts and lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json(v) for v in value]
    return value


def _from_json_row(row: dict) -> dict:
    """A row read back: None (a non-finite number written) becomes NaN again."""
    return {k: (math.nan if v is None else v) for k, v in row.items()}


def clip_path(out: Path, name: str) -> Path:
    """The file of case ``name`` under the output directory ``out``."""
    return out / CLIP_DIR / f"{name}.json"


def read_record(path: Path) -> dict | None:
    """A clip file (rows with NaN restored), or None when absent or unreadable."""
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or not isinstance(record.get("rows"), list):
        return None
    record["rows"] = [_from_json_row(r) for r in record["rows"]]
    return record


def write_record(path: Path, record: dict) -> None:
    """Write a case's record atomically as strict JSON."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(to_json(record), indent=1, allow_nan=False) + "\n")
