"""Shared steps of the built clips with known ground reaction (``problems.contact.synthetic_running``,
``problems.contact.synthetic_flight``): the source clip's poses of the 12-part body, resampled;
which feet touch the source's ground; the Newtonian centre of mass (``problems.contact.ballistic``)
with the feet kept on their paths (``problems.contact.foot_lock``); and the motion file of
the result, the body's own landmarks with seeded Gaussian marker noise.

Why the body's landmarks: the estimate fits the same 12-part body to the file, so the
truth m (a_com - g) is that of the body it fits (segment lengths re-estimated from the
noisy landmarks; the mass and height are the source's).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.interpolate import CubicSpline

from dynamics.body3d import Body3D
from dynamics.gravity import STANDARD_GRAVITY
from dynamics.quaternion import hemisphere_continuous
from problems.contact.ballistic import Path, ground_reaction, impulse_error, make_newtonian, stance_intervals
from problems.contact.foot_lock import lock_feet
from problems.common.cli import fail
from problems.mocap.motion import Motion, MotionError
from problems.mocap.motion_file import read_motion, write_motion

NOISE_M = 0.003
"""m: standard deviation of the Gaussian noise added to every landmark coordinate, the
order of optical motion capture's joint-centre noise."""
CONTACT_HEIGHT_M = 0.025
"""m: a foot touches the source's ground while its lowest contact point is below this
height above it (the DeepMimic feet sink up to 6.8 cm into their ground and lift 2-3 cm
off it while rolling onto the toes)."""
FOOT_SEGMENTS = {"l": ("l_foot",), "r": ("r_foot",)}
SOLE_TOLERANCE_M = 0.001
"""m: on a built clip's contact frame the foot's lowest contact point is within this of its ground."""
ROUNDS = 5
"""Builds at most, each without the contact frames on which the previous one left a foot off the ground."""


def source_poses(motion: Motion) -> tuple[Body3D, np.ndarray]:
    """The 12-part body of the source clip and its fitted poses (T, n_q)."""
    from problems.mocap.kinematic_fit import fit_motion

    fit = fit_motion(motion)
    return fit.body, fit.q


def resample(body: Body3D, q: np.ndarray, fps_in: float, fps_out: float) -> np.ndarray:
    """Poses at ``fps_out`` over the same time span: cubic splines of every coordinate,
    quaternions renormalised and hemisphere-continuous."""
    t = np.arange(len(q)) / fps_in
    times = np.arange(0.0, t[-1] + 1e-9, 1.0 / fps_out)
    out = body.normalize_q(CubicSpline(t, q)(times))
    for o in body.quaternion_offsets:
        out[:, o:o + 4] = hemisphere_continuous(out[:, o:o + 4])
    return out


def sole_heights(body: Body3D, q: np.ndarray, normal: np.ndarray, offset: float) -> dict:
    """side ("l"/"r") -> (T,) m: the height of the foot's lowest contact point above the plane."""
    n = len(q)
    points = np.asarray(body.contact_points.map(n)(q.T)).reshape(3, -1, n, order="F").transpose(2, 1, 0)
    segments = np.array(body.contact_point_segments)
    return {side: (points[:, np.isin(segments, names)] @ np.asarray(normal, float)).min(axis=1) - offset
            for side, names in FOOT_SEGMENTS.items()}


def foot_contact(body: Body3D, q: np.ndarray, normal: np.ndarray, offset: float,
                 height: float = CONTACT_HEIGHT_M) -> dict:
    """side ("l"/"r") -> (T,) bool: the foot's lowest contact point is within ``height`` of the plane."""
    return {side: h < height for side, h in sole_heights(body, q, normal, offset).items()}


def grounding_offsets(body: Body3D, q: np.ndarray, contact: dict, ground: tuple[np.ndarray, float]) -> dict:
    """side -> (T, 3) m: the translation along the ground normal that puts the foot's lowest
    contact point on the ground, on the frames where ``contact[side]``; elsewhere that of the
    nearest contact frame (so the blend of ``foot_lock`` around a contact stays smooth)."""
    normal = np.asarray(ground[0], float) / np.linalg.norm(ground[0])
    heights = sole_heights(body, q, normal, float(ground[1]))
    out = {}
    for side, mask in contact.items():
        frames = np.flatnonzero(mask)
        if len(frames) == 0:
            out[side] = np.zeros((len(q), 3))
            continue
        nearest = frames[np.argmin(np.abs(np.arange(len(q))[:, None] - frames[None, :]), axis=1)]
        out[side] = -heights[side][nearest][:, None] * normal[None, :]
    return out


@dataclass(frozen=True)
class Built:
    """A Newtonian clip: poses, the centre-of-mass path, the ground reaction m (a_com - g)
    at the frames (T, 3) N, the per-foot contact masks, and the construction's own checks:
    ``impulse_error_ns`` (N s, ``ballistic.impulse_error``), ``flight_acceleration_error``
    (m/s^2, the largest |second difference of the poses' centre of mass - g| over frames
    whose neighbours are in flight too), ``foot_drift_m`` (the largest distance a foot
    landmark moved on a contact frame from its target: the source path, put on the ground
    when the build was given one), and with a ground ``grounding_max_m`` (the largest
    translation that put a foot on it) and ``sole_height_max_m`` (the largest |height of
    a foot's lowest contact point above the ground| on its contact frames, after the build)."""

    body: Body3D
    t: np.ndarray
    q: np.ndarray
    path: Path
    force: np.ndarray
    contact: dict
    impulse_error_ns: float
    flight_acceleration_error: float
    foot_drift_m: float
    grounding_max_m: float = 0.0
    sole_height_max_m: float = float("nan")

    @property
    def flight_fraction(self) -> float:
        return float(np.mean(~self.path.in_stance(self.t)))


def build_newtonian(body: Body3D, q: np.ndarray, fps: float, contact: dict, gravity: np.ndarray,
                    ground: tuple[np.ndarray, float] | None = None) -> Built:
    """Make ``q`` Newtonian (``problems.contact.ballistic``) with the feet kept on their
    paths where ``contact`` says they touch (``problems.contact.foot_lock``); with a
    ``ground`` (unit normal, offset m) those paths are first moved along its normal so that
    the foot's lowest contact point is on it (``grounding_offsets``): a built clip's feet
    touch its own ground (the DeepMimic jump's soles hover up to 3 cm above its ground
    before the take-off, the run's sink up to 6.8 cm into it). A contact frame on which the
    leg cannot put the foot on the ground (its lowest point ends more than
    ``SOLE_TOLERANCE_M`` off it: the Newtonian centre of mass is higher than the source's
    at a touch-down) is not a contact frame, and the clip is built again without it (at
    most ``ROUNDS`` times)."""
    contact = {side: np.asarray(mask, bool) for side, mask in contact.items()}
    for _ in range(ROUNDS):
        built = _build_once(body, q, fps, contact, gravity, ground)
        if ground is None:
            return built
        heights = sole_heights(body, built.q, *ground)
        off = {side: contact[side] & (np.abs(heights[side]) > SOLE_TOLERANCE_M) for side in contact}
        if not any(mask.any() for mask in off.values()):
            return built
        contact = {side: contact[side] & ~off[side] for side in contact}
    return built


def _build_once(body: Body3D, q: np.ndarray, fps: float, contact: dict, gravity: np.ndarray,
                ground: tuple[np.ndarray, float] | None) -> Built:
    """One build of ``build_newtonian`` with the given contact masks."""
    from problems.contact.ballistic import centre_of_mass
    from problems.contact.foot_lock import FOOT_LANDMARKS

    t = np.arange(len(q)) / fps
    touching = np.logical_or.reduce(list(contact.values()))
    _, path = make_newtonian(body, q, t, stance_intervals(touching, t), gravity)
    offsets = None if ground is None else grounding_offsets(body, q, contact, ground)
    out = lock_feet(body, q, t, path, contact, foot_offset=offsets)
    com = centre_of_mass(body, out)
    flight = ~path.in_stance(t)
    inside = flight[1:-1] & flight[2:] & flight[:-2]
    second = (com[2:] - 2 * com[1:-1] + com[:-2]) * fps ** 2
    flight_error = float(np.max(np.abs(second[inside] - gravity))) if inside.any() else 0.0
    rows = [body.landmark_names.index(f"{side}_{name}") for side in contact for name in FOOT_LANDMARKS]
    before = np.asarray(body.landmarks.map(len(q))(q.T)).reshape(3, -1, len(q), order="F")[:, rows]
    if offsets is not None:
        before = before + np.repeat(np.stack([offsets[side].T for side in contact], axis=1), len(FOOT_LANDMARKS), axis=1)
    after = np.asarray(body.landmarks.map(len(q))(out.T)).reshape(3, -1, len(q), order="F")[:, rows]
    drift = np.linalg.norm(after - before, axis=0).reshape(len(contact), len(FOOT_LANDMARKS), len(q))
    masks = np.array([contact[side] for side in contact])
    foot_drift = float(np.max(np.where(masks[:, None, :], drift, 0.0)))
    grounding, sole = 0.0, float("nan")
    if ground is not None:
        grounding = max(float(np.max(np.linalg.norm(offsets[side][contact[side]], axis=1), initial=0.0)) for side in contact)
        heights = sole_heights(body, out, *ground)
        sole = max(float(np.max(np.abs(heights[side][contact[side]]), initial=0.0)) for side in contact)
    return Built(body, t, out, path, ground_reaction(path, t, body.total_mass, gravity), contact,
                 impulse_error(path, body.total_mass, gravity), flight_error, foot_drift, grounding, sole)


def landmark_motion(built: Built, fps: float, names: tuple[str, ...], source: Motion, noise: float, seed: int,
                    description: str, reference_grf=None, reference_ground=None, reference_attrs=None) -> Motion:
    """The motion file of ``built``: the body's landmarks ``names`` plus seeded Gaussian
    noise of ``noise`` m per coordinate, the source's subject, the clean landmarks as
    ``/reference/joints/positions``."""
    body, q = built.body, built.q
    clean = np.asarray(body.landmarks.map(len(q))(q.T)).reshape(3, -1, len(q), order="F").transpose(2, 1, 0)
    clean = clean[:, [body.landmark_names.index(n) for n in names]]
    rng = np.random.default_rng(seed)
    noisy = clean + noise * rng.standard_normal(clean.shape)
    weight = body.total_mass * STANDARD_GRAVITY
    attrs = {"construction": description, "noise_m": float(noise), "seed": int(seed),
             "flight_fraction": built.flight_fraction, "impulse_error_ns": built.impulse_error_ns,
             "flight_acceleration_error_mps2": built.flight_acceleration_error, "foot_drift_m": built.foot_drift_m,
             "grounding_max_m": built.grounding_max_m, "sole_height_max_m": built.sole_height_max_m,
             "mean_vertical_force_bw": float(np.mean(built.force[:, 2]) / weight),
             "total_force_n": built.force, **(reference_attrs or {})}
    return Motion(fps=fps, up=np.array([0.0, 0.0, 1.0]), source=description, names=names, positions=noisy,
                  subject=source.subject, reference_grf=reference_grf, reference_ground=reference_ground,
                  reference_positions=clean, reference_attrs=attrs)


def build_and_write(source_path: str, out_path: str, build: Callable[[Motion], tuple[Motion, Built]]) -> int:
    """The builders' command body: read the source clip, build from it, write the built motion
    file and print what the physics checks gave. Bad input ends in one line and exit 2."""
    try:
        source = read_motion(source_path)
    except MotionError as exc:
        fail(str(exc))
    try:
        motion, built = build(source)
    except ValueError as exc:
        fail(f"{source_path}: {exc}")
    write_motion(out_path, motion)
    print(f"wrote {out_path}: {motion.n_frames} frames, flight {100 * built.flight_fraction:.1f} %, impulse error "
          f"{built.impulse_error_ns:.1e} N s, flight acceleration error {built.flight_acceleration_error:.1e} m/s^2, "
          f"foot drift {1000 * built.foot_drift_m:.1f} mm, feet put on the ground by up to "
          f"{1000 * built.grounding_max_m:.1f} mm, lowest sole point within {1000 * built.sole_height_max_m:.1f} mm "
          f"of it on contact frames")
    return 0
