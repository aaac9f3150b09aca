"""OpenSim storage files (``.mot``, ``.sto``, text): reader, and the force sets of a GRF file.

Layout: header lines (``name``, ``version=1``, ``nRows=``, ``nColumns=``, ``inDegrees=``,
free text) up to a line ``endheader``; then one tab- or space-separated row of column
names, the first ``time``; then ``nRows`` rows of numbers.

Time column. Storage files print time with few decimals (the Gait2354 GRF file has 4:
0, 0.0017, 0.0033, ... at 600 Hz), so the printed column is a rounded uniform grid. When
every printed time lies within half a unit of its last printed decimal of the uniform
grid from the first to the last time, :func:`read_storage` returns that grid (times
``t0 + i (t1 - t0) / (n - 1)``), not the rounded column; otherwise the column as printed.

GRF files hold one or more *force sets*, each with the columns ``PREFIX_vx/vy/vz`` (force,
N), ``PREFIX_px/py/pz`` (centre of pressure, m) and optionally torques, e.g.
``ground_force_v{x,y,z}``, ``ground_force_p{x,y,z}`` and the same with a ``1_`` prefix.
The file itself does not say which body a set acts on (OpenSim's ExternalLoads ``.xml``
does); :mod:`problems.mocap.formats.grf` states the rule used.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from problems.mocap.formats.common import FormatError


@dataclass(frozen=True, eq=False)
class Storage:
    """An OpenSim storage table: ``columns`` (after ``time``), ``data`` (n, len(columns)),
    ``time`` (n,) s (the uniform grid where the printed column is one, see above),
    ``printed_time`` (n,) s the column as printed, and the header's ``key=value`` lines."""

    columns: tuple[str, ...]
    time: np.ndarray
    data: np.ndarray
    header: dict[str, str]
    printed_time: np.ndarray

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]


def _decimals(text: str) -> int:
    text = text.strip().lower()
    if "e" in text:
        return 15
    return len(text.split(".", 1)[1]) if "." in text else 0


def _uniform_time(printed: list[str], values: np.ndarray) -> np.ndarray:
    n = len(values)
    if n < 3:
        return values
    grid = values[0] + np.arange(n) * (values[-1] - values[0]) / (n - 1)
    half_unit = np.array([0.5 * 10.0 ** -_decimals(s) for s in printed])
    if np.all(np.abs(grid - values) <= half_unit * (1 + 1e-9) + 1e-12):
        return grid
    return values


def read_storage(path: str | os.PathLike[str]) -> Storage:
    """Read an OpenSim ``.mot``/``.sto`` file; problems raise :class:`FormatError`."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise FormatError(path, f"cannot read: {exc.strerror or exc}") from None
    end = next((i for i, line in enumerate(lines) if line.strip().lower() == "endheader"), None)
    if end is None:
        raise FormatError(path, "not an OpenSim storage file (no 'endheader' line)")
    header = {}
    for line in lines[:end]:
        key, sep, value = line.partition("=")
        if sep:
            header[key.strip()] = value.strip()
    body = [line for line in lines[end + 1:] if line.strip()]
    if not body:
        raise FormatError(path, "no column names after 'endheader'")
    names = re.split(r"\t| +", body[0].strip())
    if names[0].lower() != "time":
        raise FormatError(path, f"the first column must be 'time', got {names[0]!r}")
    if len(set(names)) != len(names):
        raise FormatError(path, "duplicate column names")
    printed, rows = [], []
    for number, line in enumerate(body[1:], start=2):
        cells = line.split()
        if len(cells) != len(names):
            raise FormatError(path, f"data row {number - 1} has {len(cells)} values for {len(names)} columns")
        try:
            rows.append([float(c) for c in cells])
        except ValueError:
            raise FormatError(path, f"data row {number - 1}: a value is not a number") from None
        printed.append(cells[0])
    if not rows:
        raise FormatError(path, "no data rows")
    data = np.array(rows)
    if not np.all(np.isfinite(data)):
        raise FormatError(path, "non-finite values (NaN or inf) in the data")
    if np.any(np.diff(data[:, 0]) <= 0):
        raise FormatError(path, "time is not strictly increasing")
    if "nRows" in header and header["nRows"].isdigit() and int(header["nRows"]) != len(rows):
        raise FormatError(path, f"nRows={header['nRows']} but the file has {len(rows)} data rows")
    return Storage(tuple(names[1:]), _uniform_time(printed, data[:, 0]), data[:, 1:], header, data[:, 0])


@dataclass(frozen=True, eq=False)
class ForceSet:
    """One force set of a GRF storage: ``force`` and ``cop`` (n, 3) in the file's axes
    (N, m) at ``time`` (n,) s."""

    name: str
    time: np.ndarray
    force: np.ndarray
    cop: np.ndarray


def force_sets(storage: Storage, path: str | os.PathLike[str] | None = None) -> list[ForceSet]:
    """The force sets of a GRF storage, in column order: every prefix P with the six
    columns ``P{v,p}{x,y,z}`` (``P`` ends in ``_``, e.g. ``ground_force_``; reported
    without it). At least one set, or :class:`FormatError`."""
    sets = []
    for name in storage.columns:
        if name.endswith("_vx"):
            prefix = name[:-2]
            needed = [prefix + k + a for k in "vp" for a in "xyz"]
            if all(n in storage.columns for n in needed):
                cols = [storage.column(n) for n in needed]
                sets.append(ForceSet(prefix.rstrip("_"), storage.time, np.stack(cols[:3], axis=1),
                                     np.stack(cols[3:], axis=1)))
    if not sets:
        raise FormatError(path, "no force set (columns PREFIX_vx/vy/vz and PREFIX_px/py/pz) in this storage file")
    return sets

