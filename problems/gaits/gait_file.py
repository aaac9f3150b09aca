"""The gait file (HDF5): one periodic step of a walker with its verdict.

Root attributes: ``model``, ``status`` ("solved" or "failed"), ``reason``, ``slope_deg``,
``speed_kmh``, ``step_length_m``, ``period_s``, ``cost``, ``resim_error`` (max |x(T+) - x0|
of the adaptive re-simulation from ``/x0``), ``transcription_error`` (the same for the
transcription's own initial state, before refinement to the exact orbit), ``stable``,
``max_floquet``, ``method``, ``intervals``, ``iterations``, ``wall_time_s``,
``knee_sequence``.
Datasets: ``/t`` (N,) s and ``/x`` (N, nx) the step's states at the collocation points
(phases concatenated; a knee strike repeats its time), ``/x0`` the state just after heel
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


def write_gait(path: str | Path, gait: Gait, model) -> None:
    """Write ``gait`` atomically to ``path``."""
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
        f.attrs["wall_time_s"] = gait.solution.wall_time
        f.attrs["knee_sequence"] = gait.request.knee_sequence if gait.request.walker.has_knees else ""
        f["t"] = gait.times
        f["x"] = gait.states
        f["x0"] = gait.x0
        f["state_names"] = string_array(model.state_names)
        f["torques"] = gait.torques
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
