"""Scores of a smoothing method against the clean clip of a corpus clip (issue 12 items 4, 5).

Every method's output is turned into an :class:`Output` (positions at its own rate, and the
ground, gravity and forces when the method estimates them) and scored by :func:`score`
against the corpus clip (a :class:`Motion` whose ``reference_positions`` is the clean clip,
with ``reference_ground`` and, for the OpenSim walk, ``reference_grf``).

Sampling: the output is read at the clean clip's frame times k / fps (exactly the output's
own frame when that time is one of them to 1e-9 s, as for a 120 Hz result of a 30 or 60 Hz
clip; linear interpolation in time otherwise). Joints are matched by name; a clean joint
the output lacks is NaN and is left out of the means, and ``coverage`` says what fraction of
the clean points was scored. All means ignore NaN.

Plane: a method that estimates the ground (the smoother) is scored against its own plane;
a method that does not (the baselines, the input, the clean clip) against the true plane
``/reference/ground``. On a pelvis-relative clip a method without a plane has no plane in
its frame, and the foot metrics are NaN ("n/a"). Heights are signed distances
h(p) = n . p - offset (m, positive above). Foot points: heel, toe and mtp of both feet
(:data:`FOOT_POINTS`; the ankle is a joint centre, not a point of the sole).

Sole points: the file's heel and toe are markers, not the sole: on the OpenSim walk they are
shoe markers 3.4 cm (toe) and 8 cm (heel) above the floor in stance, so the clean clip itself
"floats" 47 mm by the joint-based float, and no output can reach a few millimetres on them.
A method that has a body (the smoother: its poses ``q`` of :class:`dynamics.body3d.Body3D`)
is therefore also scored on the body's 8 sole contact points (heel and toe, medial and
lateral, of both feet: the points its contact law acts on), keys ``skate_sole_mm``,
``penetration_sole_mm``, ``float_sole_mm``; the clean clip's sole points are those of the
kinematic fit of the clean clip (:func:`clean_soles`), the floor the body model allows, and
a baseline's are those of the kinematic fit of its output (:func:`fitted_soles`; world-frame
clips only), scored against the true plane like its markers.

Environment: ``ground_angle_deg`` is the angle between the estimated and the true plane
normals; ``ground_offset_mm`` is :func:`ground_offset_error_mm`; ``gravity_angle_deg`` is
the angle between the estimated direction of pull and -``up`` of the file (the true gravity:
every reference ground here is level, normal = up). ``root_force_pct`` is
:func:`root_force_rms_pct`. These are NaN for methods that estimate no environment / force.

Pelvis-relative clips: MPJPE and the acceleration error are pelvis-aligned (the output and
the clean clip each minus their own pelvis, frame by frame), as is usual for trackers that
give no global position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Mapping

import numpy as np

from problems.mocap.gap_fill import fill_gaps
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.lengths import body_for
from problems.mocap.motion import Motion
from problems.smooth.result import SmoothResult

G = 9.81                    # m/s^2, for body weight
FOOT_POINTS = ("l_heel", "l_toe", "l_mtp", "r_heel", "r_toe", "r_mtp")
CONTACT_HEIGHT_M = 0.02     # skate: a foot point within 2 cm of the plane is in contact
SKATE_RATE_HZ = 30.0
PLATE_THRESHOLD_N = 20.0    # a plate is loaded above 20 N vertical
TIME_TOL_S = 1e-9


@dataclass(frozen=True, eq=False)
class Output:
    """One method's output. Frame k of ``positions`` (T, J, 3) m, ``grf`` side -> (T, 3) N
    and ``root_force`` (T, 3) N is at time k / ``fps`` s. ``ground`` (unit normal, offset m)
    and ``gravity`` (unit direction of pull) only for methods that estimate them."""

    fps: float
    names: tuple[str, ...]
    positions: np.ndarray
    ground: tuple[np.ndarray, float] | None = None
    gravity: np.ndarray | None = None
    grf: Mapping[str, np.ndarray] | None = None
    root_force: np.ndarray | None = None
    mass_kg: float | None = None
    soles: np.ndarray | None = None


SOLE_SEGMENTS = ("l_foot", "r_foot")
BODY_CHECK_M = 1e-6


def body_points(body, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(landmarks (T, L, 3), sole contact points (T, 8, 3)) m of ``body`` at poses ``q`` (T, n_q)."""
    q = np.asarray(q, dtype=np.float64)
    T = len(q)

    def frames(f) -> np.ndarray:
        return np.asarray(f.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)

    soles = [k for k, seg in enumerate(body.contact_point_segments) if seg in SOLE_SEGMENTS]
    return frames(body.landmarks), frames(body.contact_points)[:, soles]


def result_soles(result: SmoothResult, motion: Motion) -> np.ndarray | None:
    """(T, 8, 3) sole points of the smoother's poses, on the body the smoother fitted to
    ``motion`` (:func:`problems.mocap.lengths.body_for`, the same lengths). None when that
    body does not reproduce ``result.joints`` to 1 micrometre (a different body was used)."""
    body = body_for(motion)
    landmarks, soles = body_points(body, result.q)
    idx = [body.landmark_names.index(n) for n in result.joint_names]
    if np.max(np.abs(landmarks[:, idx] - np.asarray(result.joints))) > BODY_CHECK_M:
        return None
    return soles


def fitted_soles(motion: Motion, positions: np.ndarray) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
    """(soles (T, 8, 3), landmark names, landmarks (T, L, 3)) m of the kinematic fit
    (:func:`problems.mocap.kinematic_fit.fit_motion`, its default 16 Hz smoothness and robust
    loss) of world-frame ``positions`` (T, J, 3) of ``motion``'s joints at its rate: the body's
    sole points under a track that has no body of its own (the clean clip, a baseline's output)."""
    track = replace(motion, positions=np.asarray(positions, dtype=np.float64), confidence=None,
                    root_relative=False)
    fit = fit_motion(track)
    landmarks, soles = body_points(fit.body, fit.q)
    return soles, tuple(fit.body.landmark_names), landmarks


def kinematic_output(motion: Motion, smoothness: float, fill_foot_gaps: bool = False) -> Output:
    """The kinematic fit of ``motion``'s own (corrupted) track at the time constant
    ``smoothness`` (s) as an :class:`Output`: the fitted body's joints and, on a world-frame
    track, its sole points (the smoother's start, scored like the methods). With
    ``fill_foot_gaps`` the fit is refitted by :func:`problems.mocap.gap_fill.fill_gaps` as the
    smoother does with ``SmoothOptions.fill_foot_gaps`` (whole-foot gaps' lower legs towards the
    other leg's)."""
    fit = fit_motion(motion, smoothness=smoothness)
    if fill_foot_gaps:
        fit = fill_gaps(motion, fit, smoothness)[0]
    landmarks, soles = body_points(fit.body, fit.q)
    idx = [fit.body.landmark_names.index(n) for n in motion.names]
    return Output(fps=motion.fps, names=tuple(motion.names), positions=landmarks[:, idx],
                  soles=None if motion.root_relative else soles)


def clean_soles(motion: Motion) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
    """:func:`fitted_soles` of the clean clip ``motion.reference_positions`` (world frame)."""
    return fitted_soles(motion, np.asarray(motion.reference_positions))


def output_of_result(result: SmoothResult, motion: Motion | None = None) -> Output:
    """The smoother's result as an :class:`Output` (its plane, gravity and forces; with the
    input ``motion``, also its sole points, :func:`result_soles`)."""
    return Output(fps=result.fps, names=tuple(result.joint_names), positions=np.asarray(result.joints),
                  ground=(np.asarray(result.ground_normal, dtype=float), float(result.ground_offset)),
                  gravity=np.asarray(result.gravity_direction, dtype=float),
                  grf={k: np.asarray(v) for k, v in result.grf.items()},
                  root_force=np.asarray(result.root_force), mass_kg=result.mass_kg,
                  soles=None if motion is None else result_soles(result, motion))


def output_of_motion(motion: Motion, clean: bool = False) -> Output:
    """A motion (a baseline's output, or the input itself) as an :class:`Output` without a
    plane; ``clean=True`` takes the motion's ``reference_positions`` instead."""
    p = motion.reference_positions if clean else motion.positions
    return Output(fps=motion.fps, names=tuple(motion.names), positions=np.asarray(p))


# -- sampling ------------------------------------------------------------------------------
def sample(values: np.ndarray, fps: float, times: np.ndarray) -> np.ndarray:
    """``values`` (T, ...) with frame k at k / fps, read at ``times`` (s): the frame itself
    where a time is within 1e-9 s of one, linear interpolation otherwise. Times outside
    [0, (T - 1) / fps] (beyond the tolerance) raise ValueError."""
    v = np.asarray(values, dtype=np.float64)
    x = np.asarray(times, dtype=np.float64) * fps
    T = v.shape[0]
    tol = TIME_TOL_S * fps
    if np.any(x < -tol) or np.any(x > T - 1 + tol):
        raise ValueError(f"times {times.min():.6g}..{times.max():.6g} s lie outside the output's "
                         f"0..{(T - 1) / fps:.6g} s")
    x = np.clip(x, 0.0, T - 1)
    near = np.rint(x)
    exact = np.abs(x - near) <= tol
    k0 = np.where(exact, near, np.floor(x)).astype(int)
    k0 = np.minimum(k0, T - 1)
    k1 = np.minimum(k0 + 1, T - 1)
    w = np.where(exact, 0.0, x - k0).reshape(-1, *([1] * (v.ndim - 1)))
    return (1.0 - w) * v[k0] + w * v[k1]


def joints_by_name(output: Output, names: tuple[str, ...], times: np.ndarray) -> np.ndarray:
    """(len(times), len(names), 3) positions of ``output`` at ``times``; NaN for a name the
    output lacks."""
    p = sample(output.positions, output.fps, times)
    out = np.full((len(times), len(names), 3), np.nan)
    for j, name in enumerate(names):
        if name in output.names:
            out[:, j] = p[:, output.names.index(name)]
    return out


# -- the metrics on arrays -----------------------------------------------------------------
def _nanmean(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    return float(x[ok].mean()) if ok.any() else math.nan


def mpjpe_mm(pred: np.ndarray, clean: np.ndarray) -> float:
    """Mean per-joint position error (mm): mean over frames and joints of
    ||pred - clean|| (both (T, J, 3) m)."""
    return 1000.0 * _nanmean(np.linalg.norm(pred - clean, axis=-1))


def accel_error_mm(pred: np.ndarray, clean: np.ndarray) -> float:
    """Acceleration error (mm/frame^2): mean over interior frames and joints of
    ||a_pred - a_clean||, a_k = p_{k+1} - 2 p_k + p_{k-1} at the clean clip's frames."""
    def acc(p: np.ndarray) -> np.ndarray:
        return p[2:] - 2.0 * p[1:-1] + p[:-2]
    return 1000.0 * _nanmean(np.linalg.norm(acc(pred) - acc(clean), axis=-1))


def heights(points: np.ndarray, plane: tuple[np.ndarray, float]) -> np.ndarray:
    """Signed heights (m) n . p - offset of points (..., 3) above the plane."""
    n, d = plane
    return np.asarray(points) @ np.asarray(n) - d


def foot_skate_mm(feet: np.ndarray, plane: tuple[np.ndarray, float],
                  threshold_m: float = CONTACT_HEIGHT_M) -> float:
    """Foot skate (mm per frame): mean over consecutive frame pairs (k, k+1) and foot points
    with height <= ``threshold_m`` (2 cm; below the plane counts) at both frames, of the
    length of the displacement p_{k+1} - p_k projected on the plane. ``feet`` (T, P, 3) m,
    sampled at 30 Hz by the caller. NaN when no pair qualifies."""
    n = np.asarray(plane[0], dtype=np.float64)
    h = heights(feet, plane)
    step = np.diff(feet, axis=0)
    tangential = step - (step @ n)[..., None] * n
    near = (h[:-1] <= threshold_m) & (h[1:] <= threshold_m)
    return 1000.0 * _nanmean(np.linalg.norm(tangential, axis=-1)[near])


def penetration_mm(feet: np.ndarray, plane: tuple[np.ndarray, float]) -> float:
    """Penetration (mm): mean over frames and foot points of the depth below the plane,
    max(0, -h) (points above the plane count as 0)."""
    return 1000.0 * _nanmean(np.maximum(0.0, -heights(feet, plane)))


def float_mm(feet: np.ndarray, plane: tuple[np.ndarray, float], contact: np.ndarray) -> float:
    """Float (mm): mean over the ``contact`` frames (T,) bool of max(0, h) of the lowest
    foot point of the frame (0 when it touches or penetrates the plane)."""
    h = heights(feet, plane)
    lowest = np.min(np.where(np.isfinite(h), h, np.inf), axis=1)
    lowest = np.where(np.isinf(lowest), np.nan, lowest)
    return 1000.0 * _nanmean(np.maximum(0.0, lowest[np.asarray(contact, dtype=bool)]))


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (deg) between two 3-vectors."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    c = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def ground_offset_error_mm(plane: tuple[np.ndarray, float], truth: tuple[np.ndarray, float],
                           at_estimated: np.ndarray, at_true: np.ndarray) -> float:
    """Ground offset error (mm): mean over frames of |h_est(p_est) - h_true(p_true)|, the
    difference of the height of a body point above the estimated plane and above the true
    one. On a world-frame clip both points are the clean pelvis (the planes compared where
    the body is); on a pelvis-relative clip the output's pelvis over its plane against the
    clean pelvis over the true plane (the only frame-independent comparison)."""
    return 1000.0 * _nanmean(np.abs(heights(at_estimated, plane) - heights(at_true, truth)))


def root_force_rms_pct(root_force: np.ndarray, mass_kg: float) -> float:
    """Residual root force (% of body weight): 100 sqrt(mean_k ||r_f,k||^2) / (m g) over the
    output's own frames where the force is defined (the smoother's forward differences leave
    the last two frames NaN). NaN when no frame has a force."""
    f = np.asarray(root_force, dtype=np.float64)
    ok = np.all(np.isfinite(f), axis=-1)
    if not ok.any():
        return math.nan
    return 100.0 * math.sqrt(float(np.mean(np.sum(f[ok] ** 2, axis=-1)))) / (mass_kg * G)


def clean_contact(motion: Motion) -> np.ndarray:
    """(T,) bool, frames where the clean clip is in contact with the ground: with force
    plates, the total vertical plate force exceeds 20 N; without, some clean foot point is
    at most 2 cm above (or below) the true plane."""
    if motion.reference_grf is not None:
        up = np.asarray(motion.reference_ground[0]) if motion.reference_ground is not None else motion.up
        total = sum(np.nan_to_num(g["force"]) @ up for g in motion.reference_grf.values())
        return total > PLATE_THRESHOLD_N
    clean = np.asarray(motion.reference_positions)
    idx = [motion.names.index(n) for n in FOOT_POINTS if n in motion.names]
    return heights(clean[:, idx], motion.reference_ground).min(axis=1) <= CONTACT_HEIGHT_M


def grf_scores(grf: Mapping[str, np.ndarray], plates: Mapping[str, Mapping[str, np.ndarray]],
               up: np.ndarray) -> dict[str, float]:
    """Per foot ("left"/"right"), vertical GRF (component along ``up``) of the method against
    the plates, both (T, 3) N at the clean frames: ``grf_corr_<side>`` Pearson correlation
    over all frames; ``grf_peak_err_<side>_pct`` = 100 |max_est - max_plate| / max_plate with
    both maxima over the plate's stance frames (plate vertical > 20 N). Frames where the
    method has no force (NaN, e.g. the smoother's last two) are left out of both."""
    out: dict[str, float] = {}
    for side in ("left", "right"):
        if side not in grf or side not in plates:
            continue
        est = np.asarray(grf[side]) @ up
        ref = np.nan_to_num(np.asarray(plates[side]["force"])) @ up
        defined = np.isfinite(est)
        est, ref = est[defined], ref[defined]
        stance = ref > PLATE_THRESHOLD_N
        out[f"grf_corr_{side}"] = float(np.corrcoef(est, ref)[0, 1]) if np.std(est) > 0 else math.nan
        peak = float(ref[stance].max()) if stance.any() else math.nan
        out[f"grf_peak_err_{side}_pct"] = 100.0 * abs(float(est[stance].max()) - peak) / peak \
            if stance.any() else math.nan
    return out


# -- everything for one output ---------------------------------------------------------------
def score(output: Output, clip: Motion, root_relative: bool) -> dict[str, float | str]:
    """Every metric of ``output`` against the corpus clip ``clip`` (module docstring).
    Keys: coverage, mpjpe_mm, accel_mm, skate_mm, penetration_mm, float_mm, their
    ``*_sole_mm`` versions (outputs with sole points), plane
    ("estimated", "reference" or "none"), ground_angle_deg, ground_offset_mm,
    gravity_angle_deg, root_force_pct and, with plates, grf_corr_<side>,
    grf_peak_err_<side>_pct. NaN where a metric does not apply."""
    if clip.reference_positions is None:
        raise ValueError("the corpus clip has no clean positions (/reference/joints/positions)")
    names = clip.names
    times = clip.t
    clean = np.asarray(clip.reference_positions, dtype=np.float64)
    pred = joints_by_name(output, names, times)
    out: dict[str, float | str] = {"coverage": float(np.isfinite(pred[..., 0]).mean())}
    if root_relative:
        pelvis = names.index("pelvis")
        aligned_pred, aligned_clean = pred - pred[:, pelvis:pelvis + 1], clean - clean[:, pelvis:pelvis + 1]
    else:
        aligned_pred, aligned_clean = pred, clean
    out["mpjpe_mm"] = mpjpe_mm(aligned_pred, aligned_clean)
    out["accel_mm"] = accel_error_mm(aligned_pred, aligned_clean)

    truth = clip.reference_ground
    plane = output.ground if output.ground is not None else (None if root_relative else truth)
    out["plane"] = "estimated" if output.ground is not None else ("none" if plane is None else "reference")
    for key in ("skate_mm", "penetration_mm", "float_mm", "skate_sole_mm", "penetration_sole_mm",
                "float_sole_mm", "ground_angle_deg", "ground_offset_mm",
                "gravity_angle_deg", "root_force_pct"):
        out[key] = math.nan
    if plane is not None:
        duration = (clip.n_frames - 1) / clip.fps
        t30 = np.arange(0.0, duration + TIME_TOL_S, 1.0 / SKATE_RATE_HZ)
        out["skate_mm"] = foot_skate_mm(joints_by_name(output, FOOT_POINTS, t30), plane)
        feet = joints_by_name(output, FOOT_POINTS, times)
        out["penetration_mm"] = penetration_mm(feet, plane)
        contact = clean_contact(clip)
        out["float_mm"] = float_mm(feet, plane, contact)
        if output.soles is not None:
            out["skate_sole_mm"] = foot_skate_mm(sample(output.soles, output.fps, t30), plane)
            soles = sample(output.soles, output.fps, times)
            out["penetration_sole_mm"] = penetration_mm(soles, plane)
            out["float_sole_mm"] = float_mm(soles, plane, contact)
    if output.ground is not None and truth is not None:
        out["ground_angle_deg"] = angle_deg(output.ground[0], truth[0])
        pelvis = names.index("pelvis")
        at_estimated = pred[:, pelvis] if root_relative else clean[:, pelvis]
        out["ground_offset_mm"] = ground_offset_error_mm(output.ground, truth, at_estimated, clean[:, pelvis])
    if output.gravity is not None:
        out["gravity_angle_deg"] = angle_deg(output.gravity, -np.asarray(clip.up))
    if output.root_force is not None and output.mass_kg is not None:
        out["root_force_pct"] = root_force_rms_pct(output.root_force, output.mass_kg)
    if output.grf is not None and clip.reference_grf is not None:
        up = np.asarray(truth[0]) if truth is not None else np.asarray(clip.up)
        grf = {side: sample(f, output.fps, times) for side, f in output.grf.items()}
        out.update(grf_scores(grf, clip.reference_grf, up))
    return out
