"""Flight-heavy clips on a tilted ground with a known truth, built from the DeepMimic jump (issue 15, item 5).

``python -m problems.contact.synthetic_flight --out jump.h5 [--contact-frames 12] [--tilt-deg 8]``.

Construction (``problems.contact.newtonian_clip``): the shared ``deepmimic_jump.h5`` (60 Hz)
is fitted with the 12-part body; the window keeps ``contact_frames`` frames of contact
before the take-off and after the landing around the jump's flight (29 frames), so that
the flight is most of the clip; the whole motion is rotated by ``tilt_deg`` about a
horizontal axis through the point of the ground under the mean pelvis, so the ground
becomes the plane of normal R e_z through that point (``/reference/ground``, exact), while
gravity stays along -z; then the centre of mass is made Newtonian under gravity (ballistic
flight, C2 stance quintics, ``problems.contact.ballistic``) with the feet kept on their
rotated source paths (``problems.contact.foot_lock``), each moved along the normal so that
its lowest contact point is on the ground on its contact frames (the source's soles hover
up to 3 cm above its ground before the take-off). A person standing square to an
8 deg slope leans 8 deg off the vertical: the ground then supplies a tangential force of
about tan 8 deg = 14 % of the normal one (within friction).

The truth is the total ground reaction m (a_com - g) per frame (``/reference`` attribute
``total_force_n``, N) and its mean along z in body weights (``mean_vertical_force_bw``):
both feet stand in every stance, so the per-foot split is not known and no
``/reference/grf`` is written. With few contact frames (``--contact-frames 3``) the clip
does not determine the ground: the estimate must say so and fall back on ``up``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from dynamics import quaternion as qn
from dynamics.gravity import gravity_vector
from problems.common.cli import Parser, fail
from problems.contact.newtonian_clip import NOISE_M, Built, build_and_write, build_newtonian, foot_contact, landmark_motion, source_poses
from problems.mocap.motion import Motion

SHARED_JUMP = Path(__file__).resolve().parents[3] / "shared" / "data" / "deepmimic_jump.h5"
CONTACT_HEIGHT_M = 0.03
"""m: the jump's feet rest 2-3 cm above their ground before the take-off (toe contact of
the DeepMimic foot box), so a foot touches below 3 cm here."""
TILT_DEG = 8.0
TILT_AXIS = (np.sqrt(0.5), np.sqrt(0.5), 0.0)
"""The horizontal axis of the tilt (diagonal, so both tilt angles of the estimate are non-zero)."""


def _window(touching: np.ndarray, contact_frames: int) -> slice:
    """``contact_frames`` contact frames before the longest flight and after it."""
    flight = ~touching
    best, start = (0, -1), None
    for k, f in enumerate(np.append(flight, False)):
        if f and start is None:
            start = k
        elif not f and start is not None:
            if k - start > best[1] - best[0] + 1 and start > 0 and k < len(flight):
                best = (start, k - 1)
            start = None
    first, last = best
    if last < first:
        raise ValueError("the source clip has no flight between two contacts")
    before = np.flatnonzero(touching[:first])
    after = np.flatnonzero(touching[last + 1:]) + last + 1
    if len(before) < contact_frames or len(after) < contact_frames:
        raise ValueError(f"the source has {len(before)} contact frames before and {len(after)} after its flight, "
                         f"fewer than {contact_frames}")
    return slice(first - contact_frames, last + 1 + contact_frames)


def _rotation(axis, degrees: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation matrix and unit quaternion (w, x, y, z) of ``degrees`` about ``axis``."""
    quaternion = np.asarray(qn.from_axis_angle(np.asarray(axis, float), np.radians(degrees)), float)
    return np.asarray(qn.rotation_matrix(quaternion), float), quaternion


def build_flight(source: Motion, contact_frames: int = 12, tilt_deg: float = TILT_DEG, noise: float = NOISE_M,
                 seed: int = 0, poses: tuple | None = None) -> tuple[Motion, Built]:
    """The tilted flight-heavy clip of the module docstring; ``poses``: the source's
    (body, q) if already fitted (``newtonian_clip.source_poses``)."""
    body, q = source_poses(source) if poses is None else poses
    ground = (np.asarray(source.reference_ground[0]), float(source.reference_ground[1])) if source.reference_ground \
        else (np.array([0.0, 0.0, 1.0]), 0.0)
    contact = foot_contact(body, q, *ground, height=CONTACT_HEIGHT_M)
    window = _window(contact["l"] | contact["r"], contact_frames)
    q = np.array(q[window], float)
    contact = {side: mask[window] for side, mask in contact.items()}
    rotation, quaternion = _rotation(TILT_AXIS, tilt_deg)
    centre = np.mean(q[:, :3], axis=0)
    centre = centre - (centre @ ground[0] - ground[1]) * ground[0]  # the ground point under the mean pelvis
    q[:, :3] = centre + (q[:, :3] - centre) @ rotation.T
    q[:, 3:7] = qn.hemisphere_continuous(np.array([np.asarray(qn.product(quaternion, r), float) for r in q[:, 3:7]]))
    normal = rotation @ ground[0]
    built = build_newtonian(body, q, source.fps, contact, gravity_vector(source.up), ground=(normal, float(normal @ centre)))
    description = (f"built by problems.contact.synthetic_flight from {source.source or 'a jump'}: "
                   f"{contact_frames} contact frames each side of the flight, ground tilted {tilt_deg:g} deg, "
                   f"Newtonian centre of mass (ballistic flight), noise {1000 * noise:g} mm, seed {seed}")
    motion = landmark_motion(built, source.fps, tuple(source.names), source, noise, seed, description,
                             reference_ground=(normal, float(normal @ centre)),
                             reference_attrs={"tilt_deg": float(tilt_deg), "contact_frames": int(contact_frames)})
    return motion, built


def parser() -> Parser:
    p = Parser(prog="python -m problems.contact.synthetic_flight",
               description="Build a flight-heavy jump on a tilted ground with an exact total ground reaction "
                           "from the DeepMimic jump (Newtonian centre of mass, ballistic flight, seeded marker noise).")
    p.add_argument("--out", type=Path, required=True, help="output motion file (HDF5, FORMATS.md)")
    p.add_argument("--source", type=Path, default=SHARED_JUMP, help=f"source jump (default {SHARED_JUMP})")
    p.add_argument("--contact-frames", type=int, default=12,
                   help="frames of contact kept before the take-off and after the landing (default 12)")
    p.add_argument("--tilt-deg", type=float, default=TILT_DEG, help=f"tilt of the ground, degrees (default {TILT_DEG:g})")
    p.add_argument("--seed", type=int, default=0, help="seed of the marker noise (default 0)")
    p.add_argument("--noise-mm", type=float, default=1000 * NOISE_M,
                   help=f"standard deviation of the marker noise, mm per coordinate (default {1000 * NOISE_M:g})")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.contact_frames < 1:
        fail(f"--contact-frames must be at least 1, got {args.contact_frames}")
    if not (np.isfinite(args.tilt_deg) and abs(args.tilt_deg) < 30):
        fail(f"--tilt-deg must be a number of degrees below 30 in size, got {args.tilt_deg}")
    if not (np.isfinite(args.noise_mm) and args.noise_mm >= 0):
        fail(f"--noise-mm must be a non-negative number, got {args.noise_mm}")
    return build_and_write(args.source, args.out, lambda source: build_flight(
        source, args.contact_frames, args.tilt_deg, args.noise_mm / 1000, args.seed))


if __name__ == "__main__":
    sys.exit(main())
