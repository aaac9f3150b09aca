"""Command-line conventions shared by the tasks: one-line errors, exit status 2 for bad
input, NAME=VALUE options."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import NoReturn, Sequence

BAD_INPUT = 2
FAILED = 1


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr with exit status 2."""

    def error(self, message: str) -> NoReturn:
        """Report a usage error as one line (no usage dump) and exit with status 2."""
        fail(message)


def fail(message: str) -> NoReturn:
    """Print ``error: MESSAGE`` (one line) on stderr and exit with status 2 (bad input)."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(BAD_INPUT)


def name_values(items: Sequence[str] | None, what: str) -> dict[str, float]:
    """Parse ['NAME=VALUE', ...] into floats; raises ValueError with a clear message."""
    out: dict[str, float] = {}
    for item in items or ():
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ValueError(f"{what} must be NAME=VALUE, got {item!r}")
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"{what} {name}: {text!r} is not a number") from None
        if not math.isfinite(value):
            raise ValueError(f"{what} {name} must be finite, got {text}")
        out[name] = value
    return out



def _ancestor_problem(path: str | os.PathLike[str], target: Path) -> str | None:
    parent = target
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        return f"{os.fspath(path)}: {parent} is not a directory"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"{os.fspath(path)}: cannot write in {parent}"
    return None


def output_problem(path: str | os.PathLike[str]) -> str | None:
    """Why an output file cannot be written at ``path`` (one line naming it), or None.

    Checked before the work so that a CLI fails fast with nothing written: the path must
    not be a directory, and its nearest existing ancestor must be a writable directory
    (missing directories are created by ``atomic_path``)."""
    target = Path(path).absolute()
    if target.is_dir():
        return f"{os.fspath(path)}: is a directory; give a file name"
    return _ancestor_problem(path, target.parent)


def output_dir_problem(path: str | os.PathLike[str]) -> str | None:
    """Why an output directory cannot be used at ``path`` (one line naming it), or None:
    it must be a directory or creatable under a writable one (see :func:`output_problem`)."""
    target = Path(path).absolute()
    if target.exists() and not target.is_dir():
        return f"{os.fspath(path)}: exists and is not a directory"
    return _ancestor_problem(path, target)
