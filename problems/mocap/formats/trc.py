"""OpenSim / Motion Analysis TRC marker files (text): reader and writer.

Layout (tab separated): line 1 ``PathFileType 4 (X/Y/Z) NAME``; line 2 the header keys
(``DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame
OrigNumFrames``); line 3 their values; line 4 ``Frame# Time`` and the marker labels, each
followed by two empty cells; line 5 the ``X1 Y1 Z1 ...`` column names; then (after an
optional blank line) one row per frame: frame number, time, x y z per marker. Empty cells
are missing samples (NaN). Data rows may end with a tab.

The frame rate is the header's ``DataRate``, not the time column (it is often rounded to
milliseconds, so its steps alternate, e.g. 0.016 / 0.017 s at 60 Hz). Coordinates are
returned in metres in the file's own axes (OpenSim: Y up).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.mocap.formats.common import FormatError, Markers, unit_scale

HEADER_KEYS = ("DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
               "OrigDataStartFrame", "OrigNumFrames")


def _cells(line: str) -> list[str]:
    return line.rstrip("\r\n").split("\t")


def read_trc(path: str | os.PathLike[str], units: str | None = None) -> Markers:
    """Read a TRC file; ``units`` overrides the header's ``Units``. Any problem raises
    :class:`FormatError` (one line)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise FormatError(path, f"cannot read: {exc.strerror or exc}") from None
    lines = text.splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise FormatError(path, "not a TRC file (the first line must start with 'PathFileType')")
    keys, values = _cells(lines[1]), _cells(lines[2])
    header = {k.strip(): v.strip() for k, v in zip(keys, values)}
    for key in ("DataRate", "NumMarkers", "Units"):
        if key not in header:
            raise FormatError(path, f"TRC header lacks {key}")
    try:
        rate = float(header["DataRate"])
        n_markers = int(header["NumMarkers"])
        scale = unit_scale(units or header["Units"])
    except ValueError as exc:
        raise FormatError(path, f"bad TRC header: {exc}") from None
    if not (math.isfinite(rate) and rate > 0):
        raise FormatError(path, f"DataRate must be a positive number, got {header['DataRate']!r}")
    names = _cells(lines[3])
    if names[:2] != ["Frame#", "Time"]:
        raise FormatError(path, "line 4 must start with 'Frame#' and 'Time'")
    labels = tuple(n.strip() for n in names[2:] if n.strip())
    if len(labels) != n_markers:
        raise FormatError(path, f"NumMarkers is {n_markers} but line 4 names {len(labels)} markers")
    if len(set(labels)) != len(labels):
        raise FormatError(path, "duplicate marker labels")
    rows = []
    width = 2 + 3 * n_markers
    for number, line in enumerate(lines[5:], start=6):
        cells = _cells(line)
        if not any(c.strip() for c in cells):
            continue
        cells = cells[:width] + [""] * max(0, width - len(cells))
        extra = [c for c in _cells(line)[width:] if c.strip()]
        if extra:
            raise FormatError(path, f"line {number} has {len(_cells(line))} cells, more than the {width} of {n_markers} markers")
        try:
            rows.append([float(c) if c.strip() else math.nan for c in cells])
        except ValueError:
            raise FormatError(path, f"line {number}: a cell is not a number") from None
    if not rows:
        raise FormatError(path, "no data rows")
    if header.get("NumFrames", "").isdigit() and int(header["NumFrames"]) != len(rows):
        raise FormatError(path, f"NumFrames says {header['NumFrames']} but the file has {len(rows)} data rows (truncated?)")
    data = np.array(rows)
    if not np.all(np.isfinite(data[:, 1])):
        raise FormatError(path, "the Time column has an empty or non-finite cell")
    xyz = data[:, 2:].reshape(len(rows), n_markers, 3) * scale
    if np.isinf(xyz).any():
        raise FormatError(path, "infinite coordinate")
    partial = np.isnan(xyz).any(axis=2) & ~np.isnan(xyz).all(axis=2)
    xyz[partial] = np.nan
    return Markers(labels, xyz, rate, float(data[0, 1]), "y")


def write_trc(path: str | os.PathLike[str], labels: Sequence[str], positions: np.ndarray, rate: float,
              t0: float = 0.0, units: str = "mm") -> None:
    """Write marker (or joint-centre) trajectories ``positions`` (T, M, 3) in metres, in the
    axes the file should have (OpenSim expects Y up), atomically. NaN cells are left empty."""
    positions = np.asarray(positions, dtype=np.float64)
    T, M, _ = positions.shape
    scale = 1.0 / unit_scale(units)
    path = Path(path)
    out = [f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
           "\t".join(HEADER_KEYS),
           "\t".join([f"{rate:.2f}", f"{rate:.2f}", str(T), str(M), units, f"{rate:.2f}", "1", str(T)]),
           "\t".join(["Frame#", "Time"] + [f"{label}\t\t" for label in labels]),
           "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, M + 1)),
           ""]
    for k in range(T):
        cells = [str(k + 1), f"{t0 + k / rate:.6f}"]
        cells += ["" if math.isnan(v) else f"{v * scale:.6f}" for v in positions[k].ravel()]
        out.append("\t".join(cells))
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(out) + "\n", encoding="utf-8")
