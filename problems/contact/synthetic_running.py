"""A running clip with force plates and a known truth, built from the DeepMimic run (issue 15, item 5).

``python -m problems.contact.synthetic_running --out run_plates.h5 [--seed 0]``.

Construction (``problems.contact.newtonian_clip``): the shared ``deepmimic_run.h5`` (30 Hz)
is fitted with the 12-part body, resampled to ``FPS`` by cubic splines of the coordinates,
trimmed to start and end in the middle of a flight, and made Newtonian: the centre of
mass follows flight parabolas and C2 stance quintics (``problems.contact.ballistic``), the
stance foot kept on its source path by the leg coordinates (``problems.contact.foot_lock``),
moved along the normal so that its lowest contact point is on the ground (the source's
feet sink up to 6.8 cm into it).
The file holds the body's landmarks with seeded Gaussian noise (``NOISE_M``).

The force plates (``/reference/grf``): the total ground reaction is m (a_com - g), exact
(``ballistic.ground_reaction``). The run has no double support (a foot touches where its
lowest contact point is within 2.5 cm of the source's ground; no frame has both), so the
rule is: in a stance the whole force is on the foot that touches, the other foot's plate
reads 0, and both read 0 in flight. Centres of pressure are not known and are NaN.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from dynamics.gravity import gravity_vector
from problems.common.cli import Parser, fail
from problems.contact.newtonian_clip import NOISE_M, Built, build_and_write, build_newtonian, foot_contact, landmark_motion, resample, source_poses
from problems.mocap.motion import Motion

SHARED_RUN = Path(__file__).resolve().parents[3] / "shared" / "data" / "deepmimic_run.h5"
FPS = 60.0
"""Hz: the frame rate of the built clip (the issue's treadmill run was recorded at 60 Hz)."""
SIDES = {"l": "left", "r": "right"}


def _trim(contact: np.ndarray, stances: int | None) -> slice:
    """From the middle of the first flight to the middle of the last flight (after at most
    ``stances`` stances)."""
    flight = ~contact
    runs, start = [], None
    for k, f in enumerate(flight):
        if f and start is None:
            start = k
        if not f and start is not None:
            runs.append((start, k - 1))
            start = None
    if start is not None:
        runs.append((start, len(flight) - 1))
    if len(runs) < 2:
        raise ValueError("the source clip needs at least two flights")
    runs = runs if stances is None else runs[:stances + 1]
    middle = lambda run: (run[0] + run[1]) // 2  # noqa: E731
    return slice(middle(runs[0]), middle(runs[-1]) + 1)


def build_running(source: Motion, fps: float = FPS, noise: float = NOISE_M, seed: int = 0,
                  stances: int | None = None, poses: tuple | None = None) -> tuple[Motion, Built]:
    """The running clip (module docstring) from the source run, with at most ``stances``
    stances (None: every one the source has); ``poses``: the source's (body, q) if already
    fitted (``newtonian_clip.source_poses``)."""
    body, q = source_poses(source) if poses is None else poses
    q = resample(body, q, source.fps, fps)
    ground = (np.asarray(source.reference_ground[0]), float(source.reference_ground[1])) if source.reference_ground \
        else (np.array([0.0, 0.0, 1.0]), 0.0)
    contact = foot_contact(body, q, *ground)
    if np.any(contact["l"] & contact["r"]):
        raise ValueError("the source run has double support: the per-foot rule needs single stances")
    window = _trim(contact["l"] | contact["r"], stances)
    q = q[window]
    contact = {side: mask[window] for side, mask in contact.items()}
    built = build_newtonian(body, q, fps, contact, gravity_vector(source.up), ground=ground)
    grf = {}
    for side, name in SIDES.items():
        on = built.path.in_stance(built.t) & built.contact[side]
        grf[name] = {"force": np.where(on[:, None], built.force, 0.0), "cop": np.full((len(q), 3), np.nan)}
    unassigned = built.path.in_stance(built.t) & ~(built.contact["l"] | built.contact["r"])
    if unassigned.any():
        raise ValueError(f"{unassigned.sum()} stance frames without a foot in contact")
    description = (f"built by problems.contact.synthetic_running from {source.source or 'a run'}: "
                   f"Newtonian centre of mass (ballistic flight), {fps:g} Hz, noise {1000 * noise:g} mm, seed {seed}")
    names = tuple(source.names)
    motion = landmark_motion(built, fps, names, source, noise, seed, description, reference_grf=grf,
                             reference_ground=ground,
                             reference_attrs={"grf_rule": "single support: the whole m (a_com - g) on the foot "
                                                          "in contact; 0 in flight; cop unknown (NaN)"})
    return motion, built


def parser() -> Parser:
    p = Parser(prog="python -m problems.contact.synthetic_running",
               description="Build a running clip with exact force plates from the DeepMimic run "
                           "(Newtonian centre of mass, ballistic flight, seeded marker noise).")
    p.add_argument("--out", type=Path, required=True, help="output motion file (HDF5, FORMATS.md)")
    p.add_argument("--source", type=Path, default=SHARED_RUN, help=f"source run (default {SHARED_RUN})")
    p.add_argument("--seed", type=int, default=0, help="seed of the marker noise (default 0)")
    p.add_argument("--noise-mm", type=float, default=1000 * NOISE_M,
                   help=f"standard deviation of the marker noise, mm per coordinate (default {1000 * NOISE_M:g})")
    p.add_argument("--fps", type=float, default=FPS, help=f"frame rate of the built clip, Hz (default {FPS:g})")
    p.add_argument("--stances", type=int, help="keep at most this many stances (default: all)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not (np.isfinite(args.noise_mm) and args.noise_mm >= 0):
        fail(f"--noise-mm must be a non-negative number, got {args.noise_mm}")
    if not (np.isfinite(args.fps) and args.fps > 0):
        fail(f"--fps must be a positive number of Hz, got {args.fps}")
    if args.stances is not None and args.stances < 1:
        fail(f"--stances must be at least 1, got {args.stances}")
    return build_and_write(args.source, args.out, lambda source: build_running(
        source, args.fps, args.noise_mm / 1000, args.seed, args.stances))


if __name__ == "__main__":
    sys.exit(main())
