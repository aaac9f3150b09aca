"""What the format readers share: marker trajectories in memory, the one error they raise,
length units and the rotation that takes a source's up axis to the motion file's +z.

Readers return data in the *source* axes and in metres; :func:`up_rotation` then gives the
proper rotation to the FORMATS.md world frame (right-handed, +z up). For a Y-up source
(OpenSim, BVH) it is new = (x, -z, y), the mapping the shared data README uses.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

UNITS_M = MappingProxyType({"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048, "cmu": 0.0254 / 0.45})
"""Metres per unit. ``cmu`` is the CMU mocap database's length unit, 1/0.45 inch = 0.056444 m."""

UP_AXES = ("x", "y", "z", "-x", "-y", "-z")


class FormatError(ValueError):
    """A file that cannot be converted; the message is one line naming the file and the problem."""

    def __init__(self, path: str | os.PathLike[str] | None, problem: str):
        super().__init__(f"{os.fspath(path)}: {problem}" if path is not None else problem)
        self.problem = problem


def unit_scale(units: str) -> float:
    """Metres per unit for a unit name of :data:`UNITS_M` (case-insensitive, 'millimeters'
    etc. accepted) or a positive number given as text (metres per unit)."""
    key = units.strip().lower()
    aliases = {"meter": "m", "meters": "m", "metre": "m", "metres": "m", "millimeters": "mm",
               "millimetres": "mm", "centimeters": "cm", "centimetres": "cm", "inch": "in", "inches": "in"}
    key = aliases.get(key, key)
    if key in UNITS_M:
        return UNITS_M[key]
    try:
        value = float(key)
    except ValueError:
        raise ValueError(f"unknown length unit {units!r} (known: {', '.join(UNITS_M)}, or metres per unit as a number)") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"a unit given as a number must be positive metres per unit, got {units!r}")
    return value


def up_rotation(up: str) -> np.ndarray:
    """The proper rotation R (3x3) with R @ e_up = +z for a source up axis ``up`` in
    :data:`UP_AXES`. y -> new = (x, -z, y); x -> new = (y, z, x) (a cyclic permutation);
    z -> identity; a negative axis adds a half turn about the new x axis."""
    if up not in UP_AXES:
        raise ValueError(f"unknown up axis {up!r} (one of {', '.join(UP_AXES)})")
    base = {"z": np.eye(3),
            "y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
            "x": np.array([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]])}[up[-1]]
    if up.startswith("-"):
        base = np.diag([1.0, -1.0, -1.0]) @ base
    return base


@dataclass(frozen=True, eq=False)
class Markers:
    """Marker trajectories of one trial: ``positions`` (T, M, 3) in metres in the source
    axes (NaN where a marker is not seen), ``labels`` (M,), ``rate`` (Hz) and the time of
    the first frame ``t0`` (s). ``up`` is the source's up axis when the file says it
    (else None)."""

    labels: tuple[str, ...]
    positions: np.ndarray
    rate: float
    t0: float = 0.0
    up: str | None = None

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    def marker(self, label: str) -> np.ndarray:
        """(T, 3) trajectory of one marker; KeyError if the trial lacks it."""
        return self.positions[:, self.labels.index(label)]

    def rotated(self, R: np.ndarray) -> "Markers":
        """The same trajectories in the axes new = R @ old (up then no longer applies)."""
        return Markers(self.labels, self.positions @ np.asarray(R).T, self.rate, self.t0, None)
