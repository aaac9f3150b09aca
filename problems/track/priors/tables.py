"""The committed gait tables (results/gaits/<model>/table.csv) as the priors use them.

Rows are read with the csv module (columns as written by ``problems.gaits.table``); only
rows with status "solved" are kept. Each row gives a cyclic gait's speed (km/h), step
length (m), slope (deg), controls and pre-collision leg velocities (rad/s); the periodic
state itself is rebuilt from those (``aw_fixed_point``).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

RESULTS = Path(__file__).resolve().parents[3] / "results" / "gaits"
NON_CONTROL_COLUMNS = frozenset({"control_bounds"})
"""Columns named control_* that are not a control value (``problems.gaits.report``: the
bounds the solver used, text such as "kappa=-20.0:50.0 iota=0.0:2.0")."""
KW_GAIT_DIRECTORY = "kneed_free"
"""Where under RESULTS the KW prior's periodic gaits live (``KneedPrior.gait_file``)."""


@dataclass(frozen=True)
class GaitTable:
    """Solved gaits: ``speed`` (km/h), ``step_length`` (m), ``slope`` (deg), ``period`` (s),
    ``pre_impact`` (K, 2) stance/swing leg velocities before heel strike (rad/s),
    ``controls`` (K, n_controls) in ``control_names`` order."""

    model: str
    speed: np.ndarray
    step_length: np.ndarray
    slope: np.ndarray
    period: np.ndarray
    pre_impact: np.ndarray
    control_names: tuple[str, ...]
    controls: np.ndarray

    def nearest(self, speed_kmh: np.ndarray, step_length: np.ndarray, slope_deg: np.ndarray | float = 0.0,
                k: int = 1) -> np.ndarray:
        """(N, k) row indices of the k nearest gaits to each query, distance measured in
        units of the table's grid spacing (1 km/h, 0.1 m, 1 deg)."""
        q = np.stack(np.broadcast_arrays(np.asarray(speed_kmh, float), np.asarray(step_length, float) / 0.1,
                                         np.asarray(slope_deg, float)), axis=-1).reshape(-1, 3)
        t = np.stack([self.speed, self.step_length / 0.1, self.slope], axis=-1)
        d = np.linalg.norm(q[:, None, :] - t[None], axis=-1)
        return np.argsort(d, axis=1, kind="stable")[:, :k]

    def grid_weights(self, speed_kmh: np.ndarray, step_length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bilinear interpolation on the table's (speed, step length) grid: (rows (N, 4),
        weights (N, 4)) for queries clipped to the grid's range; needs one solved gait at
        every grid point (the level ones, slope 0)."""
        level = np.nonzero(self.slope == 0.0)[0]
        speeds, steps = np.unique(self.speed[level]), np.unique(self.step_length[level])
        grid = np.full((len(speeds), len(steps)), -1)
        grid[np.searchsorted(speeds, self.speed[level]), np.searchsorted(steps, self.step_length[level])] = level
        if (grid < 0).any():
            raise ValueError(f"{self.model} table: not a full speed x step-length grid")
        out = []
        for axis, q in ((speeds, speed_kmh), (steps, step_length)):
            q = np.clip(np.asarray(q, float), axis[0], axis[-1])
            i = np.clip(np.searchsorted(axis, q, side="right") - 1, 0, len(axis) - 2)
            out.append((i, (q - axis[i]) / (axis[i + 1] - axis[i])))
        (i, a), (j, b) = out
        rows = np.stack([grid[i, j], grid[i + 1, j], grid[i, j + 1], grid[i + 1, j + 1]], axis=1)
        weights = np.stack([(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b], axis=1)
        return rows, weights

    def kappa_iota(self, rows: int | np.ndarray) -> np.ndarray:
        """The Anthropomorphic Walker's two controls of table rows, (..., 2) (kappa, iota) in
        the table's own (model) units; ``AnthropomorphicPrior.gait_controls`` scales them to
        a person's size."""
        return self.controls[rows][..., [self.control_names.index("kappa"), self.control_names.index("iota")]]


def read_table(model: str, path: str | Path | None = None) -> GaitTable:
    """The solved rows of a gait table (default: the committed one for ``model``)."""
    path = Path(path) if path is not None else RESULTS / model / "table.csv"
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "solved"]
    if not rows:
        raise ValueError(f"{path}: no solved gait")
    names = tuple(c[len("control_"):] for c in rows[0] if c.startswith("control_") and c not in NON_CONTROL_COLUMNS)
    col = lambda name: np.array([float(r[name]) for r in rows])  # noqa: E731
    return GaitTable(model, col("speed_kmh"), col("step_length_m"), col("slope_deg"), col("period_s"),
                     np.stack([col("pre_impact_dphi_stance"), col("pre_impact_dphi_swing")], axis=1),
                     names, np.stack([col("control_" + c) for c in names], axis=1))


def bilinear_iota_fit(table: GaitTable) -> np.ndarray:
    """Least-squares c with iota ~ c0 + c1 v1 + c2 v2 + c3 v1 v2, v = pre-collision stance and
    swing leg velocities (rad/s): the thesis's Fig. 3.4 fit, the mean of the AW impulse prior."""
    v1, v2 = table.pre_impact.T
    design = np.stack([np.ones_like(v1), v1, v2, v1 * v2], axis=1)
    iota = table.controls[:, table.control_names.index("iota")]
    return np.linalg.lstsq(design, iota, rcond=None)[0]


def aw_pre_collision(walker, step_length: float, pre_impact: np.ndarray) -> np.ndarray:
    """The pre-collision state (4,) of an AW gait: both feet on the ground (phi2 = -phi1)
    with origin_shift = step length (m), the table's leg velocities (rad/s)."""
    def gap(a: float) -> float:
        return float(walker.origin_shift(np.array([-a, a, *pre_impact]))) - step_length

    a = brentq(gap, 1e-3, 0.5 * math.pi - 1e-3, xtol=1e-15)
    return np.array([-a, a, *pre_impact])


def aw_fixed_point(walker, step_length: float, pre_impact: np.ndarray, controls: np.ndarray) -> np.ndarray:
    """The periodic post-impact state of an AW gait: the impact map with the gait's
    controls applied to its pre-collision state (``aw_pre_collision``)."""
    x_minus = aw_pre_collision(walker, step_length, pre_impact)
    return np.asarray(walker.impact(x_minus, np.asarray(controls, float))).ravel()
