"""``python -m problems.smooth.cli_report IN.h5 OUT.h5``: what ``python -m problems.smooth IN.h5
--out OUT.h5`` did to a CLEAN shared clip (issue 12 item 3: the CLI on each shared clip).

The shared clips (``../shared/data``) are clean motions with a known ground
(``/reference/ground``) and no corrupted copy, so the input itself is the truth: at the
input's frames (the output read at those times, :func:`problems.smooth.metrics.sample`):

* MPJPE and acceleration error (mm, mm/frame^2) of the result against the input's joints:
  how far the physics moves a motion that needs no smoothing;
* ground normal angle (deg) and offset error (mm, at the input's pelvis) against
  ``/reference/ground``, gravity angle (deg) against ``-up``;
* residual root force RMS (% body weight) and the peak vertical GRF of each foot (body
  weights); with force plates in the input (``/reference/grf``), each foot's correlation and
  stance peak error against them (:func:`problems.smooth.metrics.grf_scores`); the solver
  status and iterations the output file records.

Reads the two files only (well under a second).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

import h5py
import numpy as np

from problems.common.cli import Parser
from problems.mocap.motion_file import MotionFileError, read_motion
from problems.smooth.metrics import (G, accel_error_mm, angle_deg, ground_offset_error_mm, grf_scores, mpjpe_mm,
                                     root_force_rms_pct, sample)


def report(input_path: Path, output_path: Path) -> list[str]:
    """The lines of the module docstring for one input and the smoother's output file."""
    source, result = read_motion(input_path), read_motion(output_path)
    with h5py.File(output_path, "r") as f:
        g = f["smooth"]
        normal, offset = np.asarray(g["ground_normal"], float), float(g.attrs["ground_offset"])
        gravity = np.asarray(g["gravity_direction"], float)
        root = np.asarray(g["root_force"], float)
        grf = {side: np.asarray(g["grf"][side], float) for side in ("left", "right")}
        status, reason = str(g.attrs["status"]), str(g.attrs["reason"])
        iterations, mass = int(g.attrs["iterations"]), float(g.attrs["mass_kg"])
        stages = ", ".join(f"{r:g} Hz {int(n)} frames {int(i)} its {s.decode() if isinstance(s, bytes) else s}"
                           for r, n, i, s in zip(g["stages"]["rate_hz"][()], g["stages"]["n_frames"][()],
                                                 g["stages"]["iterations"][()], g["stages"]["status"][()]))
    names = [n for n in source.names if n in result.names]
    times = np.asarray(source.t, float)
    times = times[times <= (result.n_frames - 1) / result.fps + 1e-9]
    truth = np.asarray(source.positions, float)[:len(times)][:, [list(source.names).index(n) for n in names]]
    pred = sample(np.asarray(result.positions, float), result.fps, times)[:, [list(result.names).index(n) for n in names]]
    up = np.asarray(source.up, float)
    lines = [f"{input_path.name} -> {output_path.name}: {source.n_frames} frames at {source.fps:g} Hz -> "
             f"{result.n_frames} at {result.fps:g} Hz; status {status} ({iterations} iterations: {stages})"
             + (f"; {reason}" if reason else ""),
             f"against the clean input ({len(names)} joints, {len(times)} frames): MPJPE {mpjpe_mm(pred, truth):.1f} mm, "
             f"acceleration error {accel_error_mm(pred, truth):.2f} mm/frame^2"]
    if source.reference_ground is not None:
        ref_n, ref_d = source.reference_ground
        pelvis = truth[:, names.index("pelvis")] if "pelvis" in names else truth.mean(axis=1)
        lines.append(f"ground: normal {angle_deg(normal, ref_n):.2f} deg, offset "
                     f"{ground_offset_error_mm((normal, offset), (np.asarray(ref_n, float), float(ref_d)), pelvis, pelvis):.1f} mm "
                     f"from /reference/ground; gravity {angle_deg(gravity, -up):.2f} deg from -up")
    weight = mass * G
    peaks = ", ".join(f"{side} {np.nanmax(f @ up) / weight:.2f}" for side, f in grf.items())
    lines.append(f"root force RMS {root_force_rms_pct(root, mass):.2f} % BW; peak vertical GRF (BW): {peaks}")
    if source.reference_grf is not None:
        plates = {side: {"force": np.asarray(p["force"], float)[:len(times)]} for side, p in source.reference_grf.items()}
        s = grf_scores({side: sample(f, result.fps, times) for side, f in grf.items()}, plates, up)
        lines.append("against the force plates: " + ", ".join(
            f"{side} r {s[f'grf_corr_{side}']:.3f}, stance peak error {s[f'grf_peak_err_{side}_pct']:.1f} %"
            for side in ("left", "right") if f"grf_corr_{side}" in s))
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.smooth.cli_report", description=__doc__.splitlines()[0])
    parser.add_argument("input", type=Path, help="the motion file given to python -m problems.smooth")
    parser.add_argument("output", type=Path, help="its output file (--out)")
    args = parser.parse_args(argv)
    try:
        lines = report(args.input, args.output)
    except (MotionFileError, KeyError, OSError) as exc:
        parser.error(f"{args.output}: not a problems.smooth output of {args.input} ({exc})")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
