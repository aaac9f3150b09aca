"""The tasks a batch can run and the unit of work: one clip through one task CLI.

A task is a command of the package whose ``main(argv) -> int`` takes the input clip as
its first argument and the output file as ``--out`` (:data:`TASKS`). The batch does not
re-implement the task: :func:`run_clip` calls that same ``main`` in the worker process,
with the batch's pass-through options, so a clip gives exactly what
``python -m problems.TASK CLIP --out OUT OPTIONS`` gives.

The command modules are looked up by name at run time (``importlib``): the batch sits above
every task, like a shell running commands, and importing a task's module statically would
load CasADi models of all three tasks into every worker.

Exit status -> clip status: 0 ``solved``; 1 ``failed`` (the task wrote its result with
status failed); 2 ``refused`` (bad or implausible input: one-line reason, nothing
written); anything else, including an exception escaping ``main``, ``error`` (a bug in
the task, reported with the exception's one-line text so the batch goes on).
"""

from __future__ import annotations

import contextlib
import importlib
import io
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping, Sequence

import h5py

REASON_CHARS = 300
"""Longest reason kept in the status table (characters)."""

STATUSES = MappingProxyType({0: "solved", 1: "failed", 2: "refused"})
DIR_PLACEHOLDER = "{dir}"
CLIP_PLACEHOLDER = "{clip}"


@dataclass(frozen=True)
class Task:
    """A task CLI: ``module`` defines ``main(argv)``; ``group`` is the HDF5 group of its
    output whose attributes hold ``status``/``reason``; ``metric`` = (group, attribute,
    scale, label with unit) of the headline number put in the status table and the plot."""

    name: str
    module: str
    group: str
    metric: tuple[str, str, float, str]


TASKS: Mapping[str, Task] = MappingProxyType({
    "contact": Task("contact", "problems.contact.estimation", "/",
                    ("/", "explained_fraction", 100.0, "root force explained (%)")),
    "smooth": Task("smooth", "problems.smooth.__main__", "smooth",
                   ("smooth", "iterations", 1.0, "IPOPT iterations")),
    "track": Task("track", "problems.track.cli", "track",
                  ("track", "frames_per_second", 1.0, "tracking speed (frames/s)")),
})


@dataclass(frozen=True)
class ClipOutcome:
    """What one clip gave: ``status`` (solved/failed/refused/error), a one-line ``reason``
    (empty when solved), the task's headline ``metric`` (NaN if none), the wall time
    ``seconds``, the captured stdout+stderr ``log`` and ``files``: path relative to the
    clip's private directory -> bytes (the main output is ``<stem>.h5``)."""

    clip: str
    status: str
    reason: str
    metric: float
    seconds: float
    log: str
    files: Mapping[str, bytes] = field(default_factory=dict)


def clip_stem(clip: str) -> str:
    """The name of a clip's outputs: its file name without the suffix."""
    return Path(clip).stem


def run_clip(task_name: str, clip: str, options: Sequence[str] = ()) -> ClipOutcome:
    """Run ``task_name``'s CLI on ``clip`` in a private temporary directory and return
    everything it produced (nothing is written outside that directory, which is removed).

    ``options`` are passed through after ``CLIP --out DIR/<stem>.h5``; in them ``{dir}``
    becomes the private directory (e.g. ``--plots {dir}/plots``) and ``{clip}`` the clip's
    stem. Never raises for a problem of the clip: that is the outcome's status."""
    task = TASKS[task_name]
    stem = clip_stem(clip)
    start = time.perf_counter()
    log = io.StringIO()
    with tempfile.TemporaryDirectory(prefix="physmotion-batch-") as tmp:
        out = Path(tmp) / f"{stem}.h5"
        argv = [clip, "--out", str(out),
                *(a.replace(DIR_PLACEHOLDER, tmp).replace(CLIP_PLACEHOLDER, stem) for a in options)]
        error = ""
        with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
            try:
                code = importlib.import_module(task.module).main(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 2
            except Exception as exc:              # a bug in the task: recorded, the batch goes on
                code, error = None, _one_line(f"{type(exc).__name__}: {exc}")
        files = {p.relative_to(tmp).as_posix(): p.read_bytes()
                 for p in sorted(Path(tmp).rglob("*")) if p.is_file()}
    text = log.getvalue()
    status = STATUSES.get(code, "error") if not error else "error"
    main_output = files.get(f"{stem}.h5")
    reason = error or _reason(status, code, text, task, main_output)
    return ClipOutcome(clip, status, reason, _metric(task, main_output), time.perf_counter() - start, text, files)


def _one_line(text: str) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= REASON_CHARS else text[:REASON_CHARS - 3] + "..."


def _reason(status: str, code: object, log: str, task: Task, output: bytes | None) -> str:
    if status == "solved":
        return ""
    if output is not None:
        attrs = _attrs(output, task.group)
        for key in ("reason", "status_reason", "solver_status"):
            if attrs.get(key):
                return _one_line(_text(attrs[key]))
    lines = [line for line in log.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("error:")]
    detail = errors[-1].removeprefix("error:").strip() if errors else (lines[-1] if lines else "")
    return _one_line(detail or f"exit status {code!r}")


def _metric(task: Task, output: bytes | None) -> float:
    group, key, scale, _ = task.metric
    if output is None:
        return float("nan")
    value = _attrs(output, group).get(key)
    try:
        return float(value) * scale
    except (TypeError, ValueError):
        return float("nan")


def _attrs(output: bytes, group: str) -> dict:
    try:
        with h5py.File(io.BytesIO(output), "r") as f:
            return dict(f[group].attrs) if group in f else {}
    except (OSError, KeyError, ValueError):
        return {}


def _text(value: object) -> str:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)
