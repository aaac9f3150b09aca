"""C3D files (binary, the biomechanics standard) through ``ezc3d``: marker trajectories and
force platforms.

Why ezc3d: C3D has three processor formats (Intel, DEC, MIPS), integer and float storage,
scale factors, several force-platform types (1-4, 6, 7) with calibration matrices, and
vendor quirks; ezc3d (pyomeca, MIT licence, a C++ core with numpy bindings, maintained and
tested against the files of many vendors) reads all of them and computes the platforms'
forces, moments and centre of pressure in the lab frame. Writing our own reader would
re-implement that for nothing.

Points come in ``POINT:UNITS`` (usually mm) and are returned in metres, in the lab's own
axes; the up axis is taken from ``POINT:Y_SCREEN`` when it names one (Vicon writes "+Z"),
else left to the caller. Samples ezc3d marks invalid (residual < 0) are NaN. Plates:
ezc3d's ``extract_forceplat_data`` gives per platform the force (N; the reaction on the
subject, walking2's Fz is positive when loaded), and the COP in ``unit_position`` at the
analog rate; times are sample / analog rate, frame times frame / point rate.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from problems.mocap.formats.common import UP_AXES, FormatError, Markers, unit_scale
from problems.mocap.formats.grf import Plate


def _ezc3d():
    try:
        import ezc3d
    except ImportError:
        raise FormatError(None, "reading C3D needs the ezc3d package (pip install ezc3d)") from None
    return ezc3d


def _value(params: dict, group: str, name: str, default=None):
    try:
        return params[group][name]["value"]
    except KeyError:
        return default


def _header_frames(path: Path) -> int | None:
    """Frame count the C3D header states (words 4-5: first and last frame), or None when it
    cannot say (more than 65535 frames). ezc3d reads a truncated file without complaint and
    sets POINT:FRAMES to what it read, so truncation is told by this count."""
    with open(path, "rb") as f:
        head = f.read(512)
        if len(head) < 512:
            return None
        f.seek(max(head[0] - 1, 0) * 512 + 3)
        processor = f.read(1)
    order = ">" if processor and processor[0] == 86 else "<"  # 84 Intel, 85 DEC, 86 MIPS (big-endian)
    first, last = struct.unpack(order + "2H", head[6:10])
    return None if last == 65535 else last - first + 1


def read_c3d(path: str | os.PathLike[str], plates: bool = True, units: str | None = None) -> tuple[Markers, list[Plate]]:
    """Markers (metres, lab axes) and force platforms (lab axes, N and m) of a C3D file;
    ``units`` overrides ``POINT:UNITS``."""
    path = Path(path)
    if not path.is_file():
        raise FormatError(path, "no such file")
    ezc3d = _ezc3d()
    try:
        c = ezc3d.c3d(str(path), extract_forceplat_data=plates)
    except (RuntimeError, ValueError, OSError, IndexError) as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise FormatError(path, f"not a readable C3D file: {detail}") from None
    params = c["parameters"]
    labels = tuple(str(s).strip() for s in _value(params, "POINT", "LABELS", []))
    raw = np.asarray(c["data"]["points"], dtype=np.float64)  # (4, M, T)
    if raw.ndim != 3 or raw.shape[1] == 0 or raw.shape[2] == 0:
        raise FormatError(path, "no 3D points")
    if len(labels) != raw.shape[1]:
        labels = labels[:raw.shape[1]] + tuple(f"point{i}" for i in range(len(labels), raw.shape[1]))
    if len(set(labels)) != len(labels):
        raise FormatError(path, "duplicate point labels")
    file_units = _value(params, "POINT", "UNITS", ["mm"])
    try:
        scale = unit_scale(units or (str(file_units[0]) if len(file_units) else "mm"))
    except ValueError as exc:
        raise FormatError(path, f"POINT:UNITS: {exc}") from None
    expected = _header_frames(path)
    if expected is not None and expected > raw.shape[2]:
        raise FormatError(path, f"truncated: the header says {expected} frames, the file holds {raw.shape[2]}")
    xyz = np.transpose(raw[:3], (2, 1, 0)) * scale
    residual = c["data"].get("meta_points", {}).get("residuals")
    if residual is not None:
        xyz[np.transpose(np.asarray(residual)[0]) < 0] = np.nan
    xyz[~np.all(np.isfinite(xyz), axis=2)] = np.nan
    rate = float(c["header"]["points"]["frame_rate"])
    if not (np.isfinite(rate) and rate > 0):
        raise FormatError(path, f"bad point rate {rate!r}")
    first = int(c["header"]["points"]["first_frame"])
    screen = str(_value(params, "POINT", "Y_SCREEN", [""])[0]).strip().lower().lstrip("+")
    up = screen if screen in UP_AXES else None
    markers = Markers(labels, xyz, rate, first / rate, up)
    out = []
    if plates:
        analog_rate = float(c["header"]["analogs"]["frame_rate"])
        for i, fp in enumerate(c["data"].get("platform", [])):
            force = np.asarray(fp["force"], dtype=np.float64).T
            cop = np.asarray(fp["center_of_pressure"], dtype=np.float64).T * unit_scale(str(fp["unit_position"]))
            t = first / rate + np.arange(force.shape[0]) / analog_rate
            out.append(Plate(f"plate{i + 1}", t, force, cop, "plate"))
    return markers, out
