"""The gait file (HDF5): one periodic step of a walker with its verdict.

Root attributes: ``model``, ``status`` ("solved" or "failed"), ``reason``, ``slope_deg``,
``speed_kmh``, ``step_length_m``, ``period_s``, ``cost``, ``resim_error`` (max |x(T+) - x0|
of the adaptive re-simulation from ``/x0``), ``transcription_error`` (the same for the
transcription's own initial state, before refinement to the exact orbit), ``stable``,
``max_floquet``, ``method``, ``intervals``, ``iterations``, ``solve_time_s`` (the
reported IPOPT solve), ``wall_time_s`` (the whole command that found the gait, all starts
and candidates included), ``knee_sequence``, ``start`` (how the search started).
Datasets: ``/t`` (N,) s and ``/x`` (N, nx) the step's states at the collocation points
of the solution (phases concatenated; a knee strike repeats its time; a failed search
may have ended on a coarser mesh than ``intervals``), ``/x0`` the state just after heel
strike (the transcription's, refined to a fixed point of the exact stride map), ``/state_names``, ``/torques`` (N, nj) with ``/torque_names``, ``/floquet``
(k, 2) real and imaginary parts of the stride map's eigenvalues, ``/resim/t`` and
``/resim/x`` the adaptive re-simulation. Groups ``/params`` (model parameters) and
``/control`` (control values), one attribute per value, SI units (angles in rad).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import h5py
import numpy as np

from problems.common.atomic import atomic_path
from problems.common.hdf5 import string_array, write_group
from problems.gaits.judge import Gait


def solution_times(gait: Gait) -> np.ndarray:
    """Times (s) of the solution's points, phases concatenated, from the solution's own
    arrays: each phase's interval count is read off its number of points (the collocation
    method's ``n_points``), so that a solution on another mesh than ``gait.problem`` (a
    failed coarse solve) is still timed and drawn correctly."""
    values, method = gait.solution.values, gait.problem.method
    times, start = [], 0.0
    for i, phase in enumerate(gait.problem.phases):
        if f"X{i}" not in values:
            break
        rows = len(values[f"X{i}"])
        intervals = phase.intervals if method.n_points(phase.intervals) == rows else \
            next(n for n in range(1, rows + 1) if method.n_points(n) == rows)
        duration = float(np.asarray(values[f"T{i}"]).squeeze())
        times.append(start + duration * method.point_times(intervals))
        start += duration
    return np.concatenate(times)


def solution_array(gait: Gait, prefix: str) -> np.ndarray:
    """The solution's per-point array ``prefix{i}`` (states X, torques ...), phases stacked."""
    values = gait.solution.values
    return np.vstack([values[f"{prefix}{i}"] for i in range(len(gait.problem.phases)) if f"{prefix}{i}" in values])


def write_gait(path: str | Path, gait: Gait, model, wall_time_s: float | None = None, start: str = "") -> None:
    """Write ``gait`` atomically to ``path``; ``wall_time_s`` is the whole command's time
    (default: the reported solve's), ``start`` how the search was started."""
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["model"] = gait.request.model
        f.attrs["status"] = gait.status
        f.attrs["reason"] = gait.reason
        f.attrs["slope_deg"] = gait.request.slope_deg
        f.attrs["speed_kmh"] = gait.speed * 3.6
        f.attrs["step_length_m"] = gait.step_length
        f.attrs["period_s"] = gait.period
        f.attrs["cost"] = gait.solution.cost
        f.attrs["resim_error"] = gait.resim_error
        f.attrs["transcription_error"] = gait.transcription_error
        f.attrs["stable"] = gait.stable
        f.attrs["max_floquet"] = float(np.max(np.abs(gait.floquet))) if gait.floquet.size else math.nan
        f.attrs["method"] = gait.request.method
        f.attrs["intervals"] = gait.problem.intervals
        f.attrs["iterations"] = gait.solution.iterations
        f.attrs["solve_time_s"] = gait.solution.wall_time
        f.attrs["wall_time_s"] = gait.solution.wall_time if wall_time_s is None else wall_time_s
        f.attrs["start"] = start
        f.attrs["knee_sequence"] = gait.request.knee_sequence if gait.request.walker.has_knees else ""
        f["t"] = solution_times(gait)
        f["x"] = solution_array(gait, "X")
        f["x0"] = gait.x0
        f["state_names"] = string_array(model.state_names)
        f["torques"] = solution_array(gait, "torques")
        f["torque_names"] = string_array(model.torque_names)
        f["floquet"] = np.column_stack([gait.floquet.real, gait.floquet.imag]) if gait.floquet.size else np.zeros((0, 2))
        if gait.resim is not None:
            f["resim/t"] = gait.resim.trajectory.times
            f["resim/x"] = gait.resim.trajectory.states
        write_group(f, "params", attrs={fld.name: getattr(model.params, fld.name)
                                        for fld in dataclasses.fields(model.params)})
        write_group(f, "control", attrs=gait.controls)


def read_gait(path: str | Path) -> dict:
    """The gait file as a dict: attrs, datasets, params and control (for tests and tools)."""
    with h5py.File(path, "r") as f:
        out = {"attrs": dict(f.attrs), "params": dict(f["params"].attrs), "control": dict(f["control"].attrs)}
        for name in ("t", "x", "x0", "torques", "floquet"):
            out[name] = f[name][()]
        out["state_names"] = [s.decode() if isinstance(s, bytes) else s for s in f["state_names"][()]]
    return out
