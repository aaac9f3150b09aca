"""Least-squares fit of the tracker's body to 3D joints: the representation floor (issue 13
item 6, "what is the best the tracker's state can express?").

The tracker's 3D body (``priors.body_pose``: rigid upper body, ball hips, hinge knees,
2-DOF ankles, segment lengths ``BodyDimensions``) is posed by the kinematic prior's state:
pelvis position (world x, y, z, m), heading (rad, ccw about z from world x), torso lean and
roll, the two thigh sagittal angles and the 13 - 3 = 10 leg DOFs of (3.17), within the
prior's limits (hips and ankles +-pi/8, knees 0..pi, thighs +-pi/2). ``fit_frames`` finds,
frame by frame, the parameters whose joints are nearest (least squares, m) to given 3D
joints over the joints both skeletons name; the mean joint error of that fit is the error
no filter with this body can beat. ``fit_dimensions`` additionally fits the segment
lengths (one set for the clip, alternating with the poses): the part of the floor due to
body proportions rather than joint placement conventions.

Parameter vector (``N_PARAMS`` = 18, ``PARAM_NAMES``): pelvis x, y, z; heading; torso_side;
torso_front; l_leg, r_leg; l/r hip_front; l/r hip_up; l/r knee; l/r ankle_side; l/r
ankle_front (rad). ``psi_from_params`` maps it to the priors' 13 DOFs (``state.DOF_NAMES``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions, Pose3D, relative_joints
from problems.track.priors.state import DOF

PARAM_NAMES = ("pelvis_x", "pelvis_y", "pelvis_z", "heading", "torso_side", "torso_front", "l_leg", "r_leg",
               "l_hip_front", "r_hip_front", "l_hip_up", "r_hip_up", "l_knee", "r_knee",
               "l_ankle_side", "r_ankle_side", "l_ankle_front", "r_ankle_front")
N_PARAMS = len(PARAM_NAMES)
_E = math.pi / 8
LOWER = np.array([-np.inf] * 6 + [-0.5 * math.pi] * 2 + [-_E] * 4 + [0.0] * 2 + [-_E] * 4)
UPPER = np.array([np.inf] * 6 + [0.5 * math.pi] * 2 + [_E] * 4 + [math.pi] * 2 + [_E] * 4)
DIM_FIELDS = tuple(f.name for f in dataclasses.fields(BodyDimensions))


def pose_of(params: np.ndarray) -> Pose3D:
    """Pose3D of parameter rows (N, N_PARAMS) (torso yaw 0: the kinematic prior's body)."""
    p = np.atleast_2d(params)
    return Pose3D(heading=p[:, 3], torso_yaw=np.zeros(len(p)), torso_side=p[:, 4], torso_front=p[:, 5],
                  leg_angle=p[:, 6:8], hip_front=p[:, 8:10], hip_up=p[:, 10:12], knee=p[:, 12:14],
                  ankle_side=p[:, 14:16], ankle_front=p[:, 16:18])


def joints_of(params: np.ndarray, dims: BodyDimensions) -> np.ndarray:
    """World joints (N, 18, 3) m (``JOINT_NAMES``) of parameter rows (N, N_PARAMS)."""
    p = np.atleast_2d(params)
    return relative_joints(pose_of(p), dims) + p[:, None, :3]


def psi_from_params(params: np.ndarray) -> np.ndarray:
    """(N, 13) the priors' 3D DOFs (``state.DOF_NAMES`` order) of parameter rows."""
    p = np.atleast_2d(params)
    psi = np.zeros((len(p), len(DOF)))
    psi[:, DOF["torso_side"]], psi[:, DOF["torso_front"]], psi[:, DOF["torso_up"]] = p[:, 4], p[:, 5], p[:, 3]
    for k, side in enumerate("lr"):
        for name, col in (("hip_front", 8), ("hip_up", 10), ("knee", 12), ("ankle_side", 14), ("ankle_front", 16)):
            psi[:, DOF[f"{side}_{name}"]] = p[:, col + k]
    return psi


@dataclass(frozen=True)
class FrameFit:
    """Per-frame fitted parameters (T, N_PARAMS), the fitted joints (T, 18, 3) m, the body."""

    params: np.ndarray
    joints: np.ndarray
    dims: BodyDimensions


def _columns(names: Sequence[str]) -> tuple[list[int], list[int]]:
    common = [n for n in JOINT_NAMES if n in names]
    return [JOINT_NAMES.index(n) for n in common], [list(names).index(n) for n in common]


def initial_params(truth: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """A start for the fit of one frame (J, 3): pelvis at the truth's, heading from the hip
    line (the person faces left-hip -> right-hip turned +90 deg), legs straight down."""
    at = {n: truth[i] for i, n in enumerate(names)}
    p = np.zeros(N_PARAMS)
    p[:3] = at["pelvis"]
    if "l_hip" in at and "r_hip" in at:
        across = at["l_hip"] - at["r_hip"]
        p[3] = math.atan2(-across[0], across[1])
    p[12:14] = 0.1
    return p


def fit_frame(truth: np.ndarray, names: Sequence[str], dims: BodyDimensions, start: np.ndarray) -> np.ndarray:
    """Parameters (N_PARAMS,) whose joints are nearest (least squares) to ``truth`` (J, 3) m
    over the common joints with finite truth, within ``LOWER``..``UPPER``."""
    ours, theirs = _columns(names)
    target = truth[theirs]
    ok = np.all(np.isfinite(target), axis=1)
    ours, target = [o for o, k in zip(ours, ok) if k], target[ok]
    x0 = np.clip(start, LOWER + 1e-9, UPPER - 1e-9)

    def rows(p: np.ndarray) -> np.ndarray:  # residual rows (n, M) of parameter rows (n, N_PARAMS)
        return (joints_of(p, dims)[:, ours] - target).reshape(len(p), -1)

    return least_squares(lambda p: rows(p[None])[0], x0, jac=lambda p: forward_jacobian(rows, p, LOWER, UPPER),
                         bounds=(LOWER, UPPER), x_scale=1.0, xtol=1e-10, ftol=1e-10).x


def fit_frames(truth: np.ndarray, names: Sequence[str], dims: BodyDimensions,
               start: np.ndarray | None = None) -> FrameFit:
    """``fit_frame`` on every frame of ``truth`` (T, J, 3), each warm-started from the last
    (the first from ``start`` or ``initial_params``)."""
    params = np.zeros((len(truth), N_PARAMS))
    p = initial_params(truth[0], names) if start is None else start
    for k in range(len(truth)):
        p = fit_frame(truth[k], names, dims, p)
        params[k] = p
    return FrameFit(params, joints_of(params, dims), dims)


def fit_dimensions(truth: np.ndarray, names: Sequence[str], dims: BodyDimensions, rounds: int = 3,
                   frames: slice = slice(None)) -> FrameFit:
    """Poses and one set of segment lengths (``BodyDimensions``, all > 0) fitted in
    ``rounds`` alternations (poses given lengths, then lengths given poses over ``frames``)."""
    fit = fit_frames(truth, names, dims)
    ours, theirs = _columns(names)
    for _ in range(rounds):
        params = fit.params[frames]
        target = truth[frames][:, theirs]
        ok = np.isfinite(target)

        def residual(v: np.ndarray) -> np.ndarray:
            d = BodyDimensions(*v)
            return np.where(ok, joints_of(params, d)[:, ours] - target, 0.0).ravel()

        v0 = np.array([getattr(fit.dims, f) for f in DIM_FIELDS])
        v = least_squares(residual, v0, bounds=(np.full_like(v0, 1e-3), np.full_like(v0, 2.0))).x
        fit = fit_frames(truth, names, BodyDimensions(*v), start=fit.params[0])
    return fit


ANCHOR_SD_M = 0.3
"""sd (m) of the pull of ``fit_keypoints``' pelvis towards the ground line's start point. It
was 5 cm; but the ground line is biased towards the camera: each frame's ground point is
the back-projection of the lowest foot keypoint, the maximum of several noisy image rows,
so a few px low, i.e. 0.2-0.3 m nearer at 8 m. Measured on the walk (kinematic prior, 200
particles, first 2 s, seed 1): 5 cm -> pelvis 0.25-0.45 m too near all along, 296 mm
absolute error; 0.3 m -> 109 mm (seed 0: 99 mm)."""

KEYPOINT_FIT_PRIOR_SD = 0.15
"""sd (rad) of the weak pull of the weakly observed DOFs (``WEAK_PARAMS``) towards 0 in
``fit_keypoints`` (and ``map_refine``): a single view leaves them nearly unobserved."""

WEAK_PARAMS = (5, 8, 9, 10, 11, 14, 15, 16, 17)
"""Columns of the DOFs pulled towards 0: the out-of-plane torso roll (torso_front), l/r
hip_front, l/r hip_up, l/r ankle_front, and the ankles' dorsiflexion l/r ankle_side (a few
keypoint pixels of the foot)."""


def fit_keypoints(pixels: np.ndarray, scores: np.ndarray, names: Sequence[str], camera, dims: BodyDimensions,
                  start: np.ndarray, sigma_px: float = 4.0, ground_sigma_m: float = 0.03,
                  anchor: np.ndarray | None = None, anchor_sd_m: float = ANCHOR_SD_M) -> tuple[np.ndarray, float]:
    """(parameters (N_PARAMS,), final cost) of the body that best explains one frame's keypoints (K, 2) px
    with scores (K,) through ``camera`` (``Camera.project``): residuals (projection - pixel)
    x score / ``sigma_px``, the lowest sole height / ``ground_sigma_m`` (a foot on z = 0),
    the out-of-plane DOFs / ``KEYPOINT_FIT_PRIOR_SD`` and, with ``anchor`` (2,) m, the pelvis
    ground point's distance from it / ``anchor_sd_m``: one frame's foot pixel fixes the depth
    only to ~8 cm per px in a low side view, the ground line of a second of frames better."""
    ours = [JOINT_NAMES.index(n) if n in JOINT_NAMES else -1 for n in names]
    use = [k for k, o in enumerate(ours) if o >= 0 and np.all(np.isfinite(pixels[k])) and scores[k] > 0.05]
    cols, target, weight = [ours[k] for k in use], pixels[use], scores[use] / sigma_px
    soles = [JOINT_NAMES.index(n) for n in JOINT_NAMES if n[2:] in ("heel", "mtp", "toe")]
    weak = list(WEAK_PARAMS)
    x0 = np.clip(start, LOWER + 1e-9, UPPER - 1e-9)
    pull = np.zeros(2) if anchor is None else np.asarray(anchor, float)

    def rows(p: np.ndarray) -> np.ndarray:  # residuals (n, M) of parameter rows (n, N_PARAMS)
        j = joints_of(p, dims)
        r = np.nan_to_num((camera.project(j[:, cols]) - target) * weight[:, None], nan=1e3)
        held = (p[:, :2] - pull) / anchor_sd_m if anchor is not None else np.zeros((len(p), 0))
        return np.concatenate([r.reshape(len(p), -1), np.min(j[:, soles, 2], axis=1)[:, None] / ground_sigma_m,
                               p[:, weak] / KEYPOINT_FIT_PRIOR_SD, held], axis=1)

    fit = least_squares(lambda p: rows(p[None])[0], x0, jac=lambda p: forward_jacobian(rows, p, LOWER, UPPER),
                        bounds=(LOWER, UPPER), loss="soft_l1", f_scale=3.0)
    return fit.x, float(fit.cost)


def forward_jacobian(rows, x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Jacobian (M, n) of ``rows`` (parameter rows (k, n) -> residual rows (k, M)) at ``x`` (n,)
    by forward differences, all n + 1 points in one call (scipy's '2-point' steps: sqrt(eps)
    x max(1, |x|), signed as x, flipped where the step would leave ``lower``..``upper``).
    Why: one batched body evaluation instead of n + 1 Python calls (the keypoint fits were
    most of a short track's start-up)."""
    h = np.sqrt(np.finfo(float).eps) * np.where(x >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(x))
    h = np.where((x + h > upper) | (x + h < lower), -h, h)
    points = x + np.diag(h)
    h = np.diagonal(points) - x
    f = rows(np.vstack([x[None], points]))
    return ((f[1:] - f[0]) / h[:, None]).T


def fit_first_frame(pixels: np.ndarray, scores: np.ndarray, names: Sequence[str], camera, dims: BodyDimensions,
                    start: np.ndarray, frames: int = 4, **options) -> np.ndarray:
    """``fit_keypoints`` of frame 0 of ``pixels`` (T, K, 2) / ``scores`` (T, K), started from
    ``start`` and again from the fits of the next ``frames`` - 1 frames (each warm-started
    from the last; a single frame's fit can stop in a local minimum): the lowest-cost one."""
    options.setdefault("anchor", start[:2])
    best, cost = fit_keypoints(pixels[0], scores[0], names, camera, dims, start, **options)
    p = best
    for k in range(1, min(frames, len(pixels))):
        p, _ = fit_keypoints(pixels[k], scores[k], names, camera, dims, p, **(options | {"anchor": None}))
        again, c = fit_keypoints(pixels[0], scores[0], names, camera, dims, p, **options)
        if c < cost:
            best, cost = again, c
    return best
