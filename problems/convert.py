"""``python -m problems.convert IN OUT``: motion-capture formats in and out of the FORMATS.md
motion and keypoint files, the format chosen by each file's extension.

The conversions, joint-centre rules, foot assignment of force plates and axis/unit
handling are documented in :mod:`problems.mocap.formats.conversion` and the modules it
names. Exit status 0 on success, 2 for bad input (one line on stderr, nothing written).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Sequence

from problems.common.cli import Parser, fail, name_values, output_problem
from problems.mocap.formats import markersets
from problems.mocap.formats.common import UNITS_M, UP_AXES
from problems.mocap.formats.conversion import INPUTS, OUTPUTS, Options, read_input, write_output
from problems.mocap.keypoints import Keypoints
from problems.mocap.motion import SEXES


def _frames(text: str) -> slice:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise ValueError(f"--frames must be START:STOP or START:STOP:STEP, got {text!r}")
    try:
        values = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        raise ValueError(f"--frames takes integers, got {text!r}") from None
    if len(values) == 3 and values[2] is not None and values[2] < 1:
        raise ValueError(f"--frames STEP must be a positive integer, got {values[2]}")
    return slice(*values)


def _sides(items: Sequence[str] | None) -> dict[str, str]:
    out = {}
    for item in items or ():
        name, sep, side = item.partition("=")
        if not sep or side not in ("left", "right"):
            raise ValueError(f"--grf-side must be NAME=left or NAME=right, got {item!r}")
        out[name] = side
    return out


def parser() -> Parser:
    formats = "; ".join(f"{k} {v}" for k, v in INPUTS.items())
    outs = "; ".join(f"{k} {v}" for k, v in OUTPUTS.items())
    p = Parser(prog="python -m problems.convert",
               description="Convert motion-capture files to and from the FORMATS.md motion and keypoint files. "
                           f"Inputs: {formats}. Outputs: {outs}.",
               epilog="examples: python -m problems.convert walk.trc walk.h5 --static static.trc --grf walk_grf.mot "
                      "--belt-speed 1.1275 --mass-kg 72.6 | python -m problems.convert trial.c3d trial.h5 "
                      "--markerset lab.toml | python -m problems.convert walk.h5 walk.bvh")
    p.add_argument("input", type=Path, help="input file (format from the extension; a directory = OpenPose JSON frames)")
    p.add_argument("output", type=Path, help="output file (.h5 motion/keypoint file, .bvh, .trc)")
    p.add_argument("--static", type=Path, metavar="FILE",
                   help="static trial (.trc/.c3d) placing landmarks the moving trial lacks, carried by the "
                        "marker clusters the marker set names (e.g. the knee and ankle markers of gait2354_landmarks), "
                        "or that gait2354_generic scales the generic OpenSim Gait2354 model to (a subject of your own); "
                        "the default gait2354 set (the OpenSim example subject's own scaled model) needs none")
    p.add_argument("--markerset", metavar="NAME|FILE.toml",
                   help=f"marker set for .trc/.c3d: built in {', '.join(markersets.BUILTIN)}, or a TOML file; "
                        "default: the built-in set whose ASIS markers the trial has")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="marker-set parameter in mm, e.g. knee_width_mm=105 (Plug-in Gait chord rules); repeatable")
    p.add_argument("--units", metavar="UNIT",
                   help=f"length unit of the input coordinates ({', '.join(UNITS_M)} or metres per unit), "
                        "overriding the file's (TRC/C3D) or the detected one (BVH); for a .trc output its unit "
                        "(default mm)")
    p.add_argument("--up", choices=UP_AXES,
                   help="the input's up axis, turned to +z (default: C3D POINT:Y_SCREEN, TRC y, BVH detected)")
    p.add_argument("--frames", type=str, metavar="START:STOP[:STEP]",
                   help="keep these source frames (Python slice, 0-based); STEP divides the frame rate")
    p.add_argument("--grf", type=Path, metavar="FILE.mot",
                   help="OpenSim GRF storage of the trial (same clock as the markers) -> /reference/grf "
                        "(a .c3d's force platforms are read from the file itself)")
    p.add_argument("--grf-side", action="append", metavar="NAME=left|right",
                   help="give a force set (e.g. ground_force, 1_ground_force) to a foot instead of the "
                        "nearest-foot rule; repeatable")
    p.add_argument("--belt-speed", type=float, default=0.0, metavar="M/S",
                   help="treadmill belt speed: express the trial in the belt frame, x' = x + v t for joints "
                        "and COP (m/s, along +x after the up rotation; default 0)")
    p.add_argument("--mass-kg", type=float, help="subject mass (kg) for /subject")
    p.add_argument("--height-m", type=float, help="subject stature (m) for /subject")
    p.add_argument("--sex", choices=SEXES, help="subject sex for /subject")
    p.add_argument("--fps", type=float, help="frame rate (Hz) of keypoint JSON (required there)")
    p.add_argument("--image-size", type=int, nargs=2, metavar=("W", "H"),
                   help="image width and height (px) for keypoint JSON that does not give them")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        for name in ("belt_speed", "mass_kg", "height_m", "fps"):
            value = getattr(args, name)
            if value is not None and not math.isfinite(value):
                raise ValueError(f"--{name.replace('_', '-')} must be finite, got {value}")
        for name in ("mass_kg", "height_m", "fps"):
            value = getattr(args, name)
            if value is not None and value <= 0:
                raise ValueError(f"--{name.replace('_', '-')} must be positive, got {value}")
        if args.image_size and min(args.image_size) <= 0:
            raise ValueError(f"--image-size must be positive, got {args.image_size}")
        options = Options(static=args.static, markerset=args.markerset, params=name_values(args.param, "--param"),
                          units=args.units, up=args.up, frames=_frames(args.frames) if args.frames else slice(None),
                          grf=args.grf, grf_sides=_sides(args.grf_side), belt_speed=args.belt_speed,
                          mass_kg=args.mass_kg, height_m=args.height_m, sex=args.sex, fps=args.fps,
                          image_size=tuple(args.image_size) if args.image_size else None)
        if problem := output_problem(args.output):
            raise ValueError(problem)
        data = read_input(args.input, options)
        write_output(args.output, data, options)
    except ValueError as exc:  # FormatError, MarkerSetError, MotionError, KeypointsError: one line each
        fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    except OSError as exc:  # unreadable input or unwritable output the checks could not foresee
        fail(f"{exc.filename or args.output}: {exc.strerror or exc}")
    what = "keypoints" if isinstance(data, Keypoints) else "joints"
    print(f"{args.input} -> {args.output}: {data.positions.shape[0]} frames at {data.fps:g} Hz, "
          f"{len(data.names)} {what} ({', '.join(data.names)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
