"""The smoother's output file: a FORMATS.md motion file of all 22 joints at the output rate
(readable by ``problems.contact`` and ``problems.smooth`` again) plus a group ``/smooth``:

=========================  ==================================================================
``/smooth`` attrs          status ("solved"/"failed"), reason, fps (Hz), iterations (IPOPT,
                           summed over stages), mass_kg, ground_offset (m), kn, gn, g_tan,
                           source (the input file)
``q``, ``q_names``         (T, 35) fitted poses (``Body3D`` coordinates) and their names
``ground_normal``          (3,) unit; the plane is ground_normal . p = ground_offset
``gravity_direction``      (3,) unit
``grf/left``, ``grf/right``    (T, 3) N, ground reaction force on each foot (world)
``cop/left``, ``cop/right``    (T, 3) m, centre of pressure on the plane (NaN if unloaded)
``joint_torques``, ``torque_names``  (T, 23) N m (``Body3D`` torque convention)
``root_force``, ``root_torque``      (T, 3) N, N m (world, about the pelvis origin)
``energy`` attrs           value of each energy term at the optimum
``stages/*``               per stage: rate_hz, n_frames, status, iterations, objective,
                           remaining_decrease (what the Gauss-Newton model still promises),
                           wall_time_s
=========================  ==================================================================

Forces and torques need frames t..t+2 (forward differences): the last two frames are NaN.
Written atomically (:func:`problems.common.atomic.atomic_path`).
"""

from __future__ import annotations

import os

import h5py
import numpy as np

from problems.common.atomic import atomic_path
from problems.mocap.motion import Motion
from problems.mocap.motion_file import write_motion
from problems.smooth.result import SmoothResult


def smoothed_motion(result: SmoothResult, motion: Motion) -> Motion:
    """The result as a world-frame motion (all 22 joints at ``result.fps``), with the input's
    subject and reference ground."""
    return Motion(fps=result.fps, up=motion.up, source=f"problems.smooth of: {motion.source}".strip(),
                  names=tuple(result.joint_names), positions=np.asarray(result.joints), subject=motion.subject,
                  reference_ground=motion.reference_ground, root_relative=False)


def write_result(path: str | os.PathLike[str], result: SmoothResult, motion: Motion, source: str = "") -> None:
    """Write ``out.h5`` (module docstring) atomically."""
    strings = h5py.string_dtype()
    with atomic_path(path) as tmp:
        write_motion(tmp, smoothed_motion(result, motion))
        with h5py.File(tmp, "a") as f:
            g = f.create_group("smooth")
            g.attrs.update({"status": result.status, "reason": result.reason, "fps": float(result.fps),
                            "iterations": int(result.iterations), "mass_kg": float(result.mass_kg),
                            "ground_offset": float(result.ground_offset), "source": source})
            for key, value in result.contact.items():
                g.attrs[key] = float(value)
            g["q"] = np.asarray(result.q)
            g["q_names"] = np.array(result.q_names, dtype=strings)
            g["ground_normal"] = np.asarray(result.ground_normal)
            g["gravity_direction"] = np.asarray(result.gravity_direction)
            for side in ("left", "right"):
                g[f"grf/{side}"] = np.asarray(result.grf[side])
                g[f"cop/{side}"] = np.asarray(result.cop[side])
            g["joint_torques"] = np.asarray(result.joint_torques)
            g["torque_names"] = np.array(result.torque_names, dtype=strings)
            g["root_force"] = np.asarray(result.root_force)
            g["root_torque"] = np.asarray(result.root_torque)
            e = g.create_group("energy")
            for key, value in result.energy.items():
                e.attrs[key] = float(value)
            s = g.create_group("stages")
            s["rate_hz"] = np.array([r.rate_hz for r in result.stages], float)
            s["n_frames"] = np.array([r.n_frames for r in result.stages], np.int64)
            s["status"] = np.array([r.solver_status for r in result.stages], dtype=strings)
            s["iterations"] = np.array([r.iterations for r in result.stages], np.int64)
            s["objective"] = np.array([r.objective for r in result.stages], float)
            s["wall_time_s"] = np.array([r.wall_time_s for r in result.stages], float)
            s["remaining_decrease"] = np.array([r.remaining_decrease for r in result.stages], float)
