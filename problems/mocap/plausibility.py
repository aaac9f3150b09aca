""""Can this be a body?": checks a motion file must pass before a task spends minutes on it.

The motion reader (:mod:`problems.mocap.motion_file`) checks the *format*: shapes, names,
finite values. A file can satisfy all of it and still not be a recording of a person: two
joints at random positions, a body ten times human size (a unit error: centimetres read as
metres), coordinates around 1e12 m, a frame rate of 1e9 Hz, a single frame. The tasks would
then run to a meaningless "solved" (a 5-frame file with only the hips went through
``problems.contact`` as solved with a 486 mm fit error) or ask numpy for terabytes. The
checks here refuse such input with one line saying why (:class:`ImplausibleMotion`, a
:class:`~problems.mocap.motion.MotionError`, so the CLIs' existing ``except MotionError``
turns it into ``error: ...`` and exit status 2), and :func:`fit_problem` turns a kinematic
fit that cannot follow the joints into a reason for the status ``failed``.

Rules (all units SI; the numbers are deliberately loose: they catch files that cannot be
a human body, not unusual humans)
--------------------------------------------------------------------------------------
* **Frame rate** in :data:`FPS_RANGE_HZ` = 1..10000 Hz (video at 1 Hz to high-speed
  capture at 10 kHz).
* **Coordinates** within :data:`MAX_COORDINATE_M` = 10 km of the origin (a lab or a
  street; geo-referenced data must be shifted first: at 1e12 m a double resolves 0.1 mm
  and the contact search grid explodes).
* **Subject** stature in :data:`HEIGHT_RANGE_M` = 0.4..2.8 m and mass in
  :data:`MASS_RANGE_KG` = 2..650 kg (newborn to the tallest and heaviest recorded adults).
* **Joints** per task (:data:`TASK_JOINTS`): ``fit`` and ``contact`` need a lower body,
  i.e. both hips, both knees and, on each side, the ankle or a foot point (heel, toe,
  mtp): the contact points are on the feet and the legs carry the root wrench. ``smooth``
  needs both hips and both knees only: it estimates the feet a track never has (held at
  the neutral pose, then placed on the ground by the contact terms: issue 12 item 2), so a
  file without foot columns is smoothed like one whose foot columns are all NaN. For ``fit`` and ``contact`` each needed joint must be present in at
  least :data:`MIN_PRESENT_FRACTION` = 50 % of the frames (:data:`TASK_PRESENT`);
  otherwise most of the motion the estimate explains would be the fit's interpolation, not
  data (``walking2.c3d`` over all frames has its hips, knees and ankles only in frames
  423-836 of 1249; trim it with ``--frames``). The smoother has its own gap rule ("too
  sparse", :mod:`problems.smooth.smoother`).
* **Frames** per task (:data:`TASK_FRAMES`): ``fit`` 3 (its smoothness term is a second
  difference), ``contact`` 10 (centred second differences lose a frame at each end, and
  the plane and three contact constants need many more equations than unknowns); the
  smoother checks its own minimum ("too short"), so ``smooth`` needs 1 here.
* **Segment lengths**: for thigh (hip-knee), shank (knee-ankle), upper arm
  (shoulder-elbow), forearm (elbow-wrist) and foot (heel-toe), the median over frames of
  each side's length must lie within a factor :data:`SEGMENT_FACTOR` = 3 of de Leva's
  length for the subject's stature and sex (:func:`dynamics.anthropometry.segment_parameters`;
  1.75 m male when the file has no ``/subject``). Real data lie in 0.55..1.21x (the shared
  and converted files; the BVH forearm the lowest); a body ten times human size, millimetres or centimetres read as
  metres, or random points fail it.
* **Keypoints** (:func:`check_keypoints`, for ``problems.track``): the frame rate as above,
  at least :data:`MIN_KEYPOINT_FRAMES` = 2 frames (the initialisation takes heading and
  speed from the first second), and every keypoint within :data:`KEYPOINT_IMAGE_FACTOR` =
  10 image sizes of the image (a detector reports points in or near the image; at 1e12 px
  the projection residuals overflow). A keypoint file at 1e9 fps made the tracker run for
  minutes on 5 frames.
* **Fit** (:func:`fit_problem`): a kinematic-fit RMS above :data:`MAX_FIT_RMS_M` = 100 mm
  means the 12-part body cannot follow the joints (the four shared files fit to 7.6-16.9 mm,
  ``python -m problems.kinematic_fit ../shared/data/*.h5``; random legs to 217 mm): the
  result is reported ``failed`` with that reason.
"""

from __future__ import annotations

import math
import os
from types import MappingProxyType
from typing import Mapping

import numpy as np

from dynamics.anthropometry import segment_parameters
from problems.mocap.keypoints import Keypoints
from problems.mocap.motion import Motion, MotionError

FPS_RANGE_HZ = (1.0, 10000.0)
MAX_COORDINATE_M = 1e4
HEIGHT_RANGE_M = (0.4, 2.8)
MASS_RANGE_KG = (2.0, 650.0)
MIN_PRESENT_FRACTION = 0.5
SEGMENT_FACTOR = 3.0
MAX_FIT_RMS_M = 0.10
MIN_KEYPOINT_FRAMES = 2
KEYPOINT_IMAGE_FACTOR = 10.0

_FOOT = ("ankle", "heel", "toe", "mtp")
_LEGS = tuple((f"{s}_hip",) for s in "lr") + tuple((f"{s}_knee",) for s in "lr")
_LOWER_BODY = _LEGS + tuple(tuple(f"{s}_{p}" for p in _FOOT) for s in "lr")

TASK_JOINTS: Mapping[str, tuple[tuple[str, ...], ...]] = MappingProxyType({
    "fit": _LOWER_BODY, "contact": _LOWER_BODY, "smooth": _LEGS})
"""Per task, the joints it needs: each entry is a tuple of alternatives (any one will do)."""

TASK_FRAMES: Mapping[str, int] = MappingProxyType({"fit": 3, "contact": 10, "smooth": 1})
"""Per task, the minimum number of frames."""

TASK_PRESENT: Mapping[str, float] = MappingProxyType({"fit": MIN_PRESENT_FRACTION, "contact": MIN_PRESENT_FRACTION,
                                                      "smooth": 0.0})
"""Per task, the fraction of frames in which each needed joint must be present."""

SEGMENTS: Mapping[str, tuple[str, str]] = MappingProxyType({
    "thigh": ("hip", "knee"), "shank": ("knee", "ankle"), "upper_arm": ("shoulder", "elbow"),
    "forearm": ("elbow", "wrist"), "foot": ("heel", "toe")})
"""de Leva segment -> the two joints (without the side prefix) whose distance it is."""


class ImplausibleMotion(MotionError):
    """A motion that reads but cannot be a human body (for a task); one-line ``problem``."""


def check_motion(motion: Motion, task: str, where: str | os.PathLike[str] | None = None) -> None:
    """Raise :class:`ImplausibleMotion` if ``motion`` cannot be a body for ``task``
    (one of :data:`TASK_FRAMES`); the rules are in the module docstring. ``where`` (e.g.
    the file name) starts the message: ``walk.h5: 2 frame(s): contact needs at least 10``."""
    if task not in TASK_FRAMES:
        raise ValueError(f"unknown task {task!r} (known: {', '.join(TASK_FRAMES)})")
    def checks() -> None:
        _check_fps(motion.fps)
        _check_subject(motion)
        _check_coordinates(motion.positions)
        _check_joints(motion, task)
        _check_segments(motion)
    _prefixed(checks, where)


def check_fps(fps: float, where: str | os.PathLike[str] | None = None) -> None:
    """Raise :class:`ImplausibleMotion` unless ``fps`` (Hz) lies in :data:`FPS_RANGE_HZ`."""
    _prefixed(_check_fps, where, fps)


def check_keypoints(keypoints: Keypoints, where: str | os.PathLike[str] | None = None) -> None:
    """Raise :class:`ImplausibleMotion` if a keypoint file cannot be a person filmed by its
    camera (frame rate, frame count, keypoints far outside the image; module docstring)."""
    def checks() -> None:
        _check_fps(keypoints.fps)
        if keypoints.n_frames < MIN_KEYPOINT_FRAMES:
            raise ImplausibleMotion(f"{keypoints.n_frames} frame(s): tracking needs at least {MIN_KEYPOINT_FRAMES}")
        size = float(max(keypoints.image_size))
        p = np.asarray(keypoints.positions)
        if np.isfinite(p).any():
            largest = float(np.nanmax(np.abs(p)))
            if largest > KEYPOINT_IMAGE_FACTOR * size:
                raise ImplausibleMotion(f"keypoints reach {largest:.3g} px, beyond {KEYPOINT_IMAGE_FACTOR:g} image sizes "
                                        f"({KEYPOINT_IMAGE_FACTOR * size:g} px) from the image")
    _prefixed(checks, where)


def _prefixed(check, where, *args) -> None:
    try:
        check(*args)
    except ImplausibleMotion as exc:
        if where is None:
            raise
        raise ImplausibleMotion(f"{os.fspath(where)}: {exc.problem}") from None


def fit_problem(rms_m: float) -> str | None:
    """The reason a kinematic fit with RMS error ``rms_m`` (m) cannot be trusted, or None."""
    if not math.isfinite(rms_m) or rms_m > MAX_FIT_RMS_M:
        return (f"kinematic fit RMS {1000 * rms_m:.0f} mm > {1000 * MAX_FIT_RMS_M:.0f} mm: "
                "the body model cannot follow these joints (not a human body, or mislabelled joints)")
    return None


def segment_ratios(motion: Motion) -> dict[str, float]:
    """Per side and segment (e.g. ``l_thigh``), the median measured length over de Leva's
    for the subject (dimensionless); segments whose joints are never both present are left out."""
    s = motion.subject
    expected = segment_parameters(s.height_m, s.mass_kg, s.sex)
    index = {n: j for j, n in enumerate(motion.names)}
    out: dict[str, float] = {}
    for segment, (a, b) in SEGMENTS.items():
        for side in "lr":
            ja, jb = index.get(f"{side}_{a}"), index.get(f"{side}_{b}")
            if ja is None or jb is None:
                continue
            d = np.linalg.norm(motion.positions[:, ja] - motion.positions[:, jb], axis=1)
            d = d[np.isfinite(d)]
            if d.size:
                out[f"{side}_{segment}"] = float(np.median(d)) / expected[segment].length
    return out


def _check_fps(fps: float) -> None:
    lo, hi = FPS_RANGE_HZ
    if not lo <= fps <= hi:
        raise ImplausibleMotion(f"fps {fps:g} Hz is outside the plausible {lo:g}..{hi:g} Hz of motion capture")


def _check_subject(motion: Motion) -> None:
    s = motion.subject
    for what, value, (lo, hi), unit in (("height_m", s.height_m, HEIGHT_RANGE_M, "m"),
                                        ("mass_kg", s.mass_kg, MASS_RANGE_KG, "kg")):
        if not lo <= value <= hi:
            raise ImplausibleMotion(f"/subject {what} {value:g} {unit} is outside the human {lo:g}..{hi:g} {unit}")


def _check_coordinates(p: np.ndarray) -> None:
    largest = float(np.nanmax(np.abs(p)))
    if largest > MAX_COORDINATE_M:
        raise ImplausibleMotion(f"coordinates reach {largest:.3g} m, beyond {MAX_COORDINATE_M:g} m from the origin "
                                "(wrong units, or shift geo-referenced data to a local origin)")


def _check_joints(motion: Motion, task: str) -> None:
    T = motion.n_frames
    if T < TASK_FRAMES[task]:
        raise ImplausibleMotion(f"{T} frame(s): {task} needs at least {TASK_FRAMES[task]}")
    present = dict(zip(motion.names, motion.present.T))
    missing = [alts for alts in TASK_JOINTS[task] if not any(a in present for a in alts)]
    if missing:
        names = ", ".join(" or ".join(alts) for alts in missing)
        what = "legs (hips and knees)" if TASK_JOINTS[task] == _LEGS else "a lower body (hips, knees, ankle or foot points)"
        raise ImplausibleMotion(f"{task} needs {what}; missing {names}")
    for alts in TASK_JOINTS[task]:
        seen = np.zeros(T, bool)
        for a in alts:
            if a in present:
                seen |= present[a]
        if seen.mean() < TASK_PRESENT[task]:
            raise ImplausibleMotion(f"{' or '.join(a for a in alts if a in present)} present in only "
                                    f"{seen.sum()} of {T} frames (< {100 * TASK_PRESENT[task]:.0f} %): "
                                    "trim the clip to where the legs are observed")


def _check_segments(motion: Motion) -> None:
    for name, ratio in segment_ratios(motion).items():
        if not 1 / SEGMENT_FACTOR <= ratio <= SEGMENT_FACTOR:
            s = motion.subject
            raise ImplausibleMotion(f"{name} is {ratio:.2f} x de Leva's length for a {s.height_m:g} m {s.sex} "
                                    f"(plausible 1/{SEGMENT_FACTOR:g}..{SEGMENT_FACTOR:g}; wrong units or not a body)")
