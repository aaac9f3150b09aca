"""What the contact studies (``support_plane_study``, ``prior_study``) share: their command
line (an output JSON file, the shared data directory, a choice of clips) and how they read
a clip, shared or built, that has a reference ground to compare with."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from problems.common.cli import Parser, fail, output_problem
from problems.contact import built_clips
from problems.mocap.motion import Motion


def study_arguments(prog: str, description: str, clips: Sequence[str], argv: Sequence[str] | None):
    """Parsed ``--out`` (JSON file, checked writable: a one-line error and exit 2 if not),
    ``--data`` (directory of the shared motion files) and ``--only`` (clips, repeatable)."""
    from problems.contact.validation import SHARED

    p = Parser(prog=prog, description=description)
    p.add_argument("--out", type=Path, required=True, help="output JSON file")
    p.add_argument("--data", type=Path, default=SHARED, help=f"directory of the shared motion files (default {SHARED})")
    p.add_argument("--only", choices=clips, action="append", help="study only this clip (repeatable)")
    args = p.parse_args(argv)
    problem = output_problem(args.out)
    if problem:
        fail(problem)
    return args


def read_study_clip(name: str, data_dir: Path, fitted: dict) -> Motion:
    """The shared clip ``name`` from ``data_dir``, or the built clip of that name (built from
    it, ``fitted`` caching the source fits); ValueError if it has no ``/reference/ground``."""
    from problems.mocap.motion_file import read_motion

    if name in built_clips.BUILT:
        motion = built_clips.build(name, data_dir, fitted)
    else:
        motion = read_motion(data_dir / f"{name}.h5")
    if motion.reference_ground is None:
        raise ValueError(f"{name}: no /reference/ground to compare with")
    return motion
