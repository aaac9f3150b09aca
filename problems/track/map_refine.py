"""Refinement of the SMC's MAP path on keypoints (issue 13 item 6; not in the thesis).

The particle filter finds the basin (which leg is forward, where the person walks), but its
MAP path is one particle's ancestry: it carries the prior's biases and the sampling noise
of every frame. Measured on the keypoint renders (``python -m problems.track.evaluation``,
300 particles): 30 of the walk's 56 mm pelvis-relative error was in the legs in the
IMAGE PLANE, i.e. visible in the keypoints; more particles did not lower it (sweep 250-2000:
63 / 56 / 54 / 54 mm). So the path is refined as a whole, starting from the MAP, by a
maximum a posteriori fit of the tracker's body (``pose_fit3d``'s 18 parameters per frame:
pelvis position m, heading, torso lean / roll, thigh angles, hip, knee, ankle angles rad,
within ``pose_fit3d.LOWER``..``UPPER``) to

    sum_frames sum_keypoints  (nu + 2) / 2 log(1 + |e|^2 / nu)      the tracker's own Student-t
                                                                    keypoint likelihood
                                                                    (``KeypointLikelihood``),
  + 1/2 sum_frames sum_joints |D_k - mean_j D_j|^2 / NEAR_M^2        stay near the MAP's shape
                                                                    (D_k = X_k - X_k^MAP),
  + 1/2 sum_frames |P_ray(mean_j D_j)|^2 J / NEAR_M^2                 and its centroid across
    + 1/2 sum_frames (ray . mean_j D_j)^2 / DEPTH_SD^2                the viewing ray; along
                                                                    the ray (one camera) only
                                                                    weakly (``DEPTH_SD``),
  + 1/2 sum_frames |(p_{k+1} - 2 p_k + p_{k-1}) / ACCEL|^2           smooth parameter paths
                                                                    (``ACCEL`` per 30-Hz frame^2,
                                                                    scaled by (30 / fps)^2),
  + 1/2 sum_frames |p_k[WEAK_PARAMS] / KEYPOINT_FIT_PRIOR_SD|^2      the weakly observed DOFs
                                                                    (out-of-plane, ankles) near 0
                                                                    (``pose_fit3d``'s pull of its
                                                                    keypoint fits, 0.15 rad),
  + 1/2 sum_single-support frames |lateral(stance ankle) / BALANCE_SD|^2
                                                                    lateral balance: the stance
                                                                    foot under the body
                                                                    (``single_support``),

by Levenberg-Marquardt on the whole path at once (iteratively reweighted: each step is
Gauss-Newton with the Student-t's weights (nu + 2) / (nu + |e|^2) at the current path, the
gradient is exact; per-frame Jacobians by batched forward differences, the banded normal
equations solved sparse), each step accepted only if the objective decreases. The start
is the body fitted to the MAP joints frame by frame (``pose_fit3d.fit_frames``); the
walker bodies' torso yaw is the one thing that parameterisation lacks (0.4 mm on the
walk). Kinematic and walker priors alike: it uses the MAP joints only.

Depth along the ray (``DEPTH_SD``; not in the thesis). The pull towards the MAP was first
1/2 sum_k |D_k|^2 / NEAR_M^2, which is exactly the shape and centroid terms above with the
centroid held at NEAR_M / sqrt(J) = 47 mm in every direction, along the ray too. That kept
the filter's depth of the walking line: the turning walk's AW MAP was +187 mm along the ray
(frames 30-190) and stayed +180 mm after refining (absolute 166 mm). The keypoints do see that
depth over a path, though not in one frame: the tracker's body fitted to the turning walk's
truth (``pose_fit3d.fit_frames``), shifted 0.2 m back along each frame's horizontal ray, loses
144 log-likelihood units over frames 30-190 (walk: 158); its best shift is -25 mm (both). The
47-mm pull cost 18 x 1/2 (0.187 / 0.2)^2 = 7.9 units a frame for that offset, ~9x what the
keypoints gain. The refined committed path had matched the image motion exactly (frames 30-190:
its motion across the ray 2.2 % longer than the truth's at a depth 2.2 % larger, the angular
motion within 0.02 %): the speed x depth ambiguity of one view, which only the body's image
size and the feet's image heights break. So along the ray (the camera's centre to the MAP's
pelvis, per frame) the centroid is pulled with sd ``DEPTH_SD`` instead; with several cameras
(depth seen) the pull stays the first form.

Lateral balance (not in the thesis). A side view does not see how far each foot is from the
body's sagittal plane (it is depth along the ray), and without a term for it the refined
feet kept the body's hip width on every frame (walk, AW, 300 particles, seed 0: the stance
ankle 78 mm lateral of the pelvis, the truth's 30 +- 15 mm (OpenSim walk ~45 mm): a walker's
stance foot is under its centre of mass, not under its hip). In the frontal plane a body in
single support is an inverted pendulum on its stance foot, lateral acceleration g / h x
(offset of the mass from the foot): human lateral sway (+-2-3 cm at the stride frequency)
needs offsets of a few cm only. So on frames of single support (``single_support``: found in
the MAP joints) the stance ankle's horizontal offset from the pelvis, across the heading, is
pulled towards 0 with sd ``BALANCE_SD``.

Ground contact (``ground_sd``, default ``GROUND_SD`` = 3 cm since session 14; not in the thesis).
With the depth along the ray nearly free the refined depth follows the keypoint body's image size:
the occluded walk of results/track/aa9b721's seed 3 has a keypoint body whose torso is 3.9 % short
and its refined pelvis 89 mm near over the whole clip. The tracker's own model has a foot on the
ground (``ground_contact``: the lowest sole point at z = 0, sd ``GROUND_SIGMA_M`` = 3 cm), and with a
calibrated camera a foot on the known ground fixes the depth; ``ground_sd`` adds that term on
every frame. Measured in results/track/ground-aa9b721 (``evaluation_refine --ground-sd 0.03`` on
aa9b721's kept filter paths): the absolute error lower on all 14 keypoint cases (AW walk / OpenSim /
turning 42.3 / 40.0 / 51.0 -> 41.7 / 34.9 / 48.5 mm; occluded seed 3 96.1 -> 79.2), pelvis-relative
within 0.5 mm, occlusion seed 3 back under target 1.20 -> 0.70 s after the box; seed 2's miss (the
filter's knee fold) stayed (24.9 %). With the AW's pre-swing (``WalkerPrior.pre_swing_s`` 0.1 s,
results/track/preswing-000bc18/ground) the occlusion criterion held on all four seeds: both became
the keypoint tracker's defaults together.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from problems.track.ground_contact import GROUND_SIGMA_M
from problems.track.pose_fit3d import (KEYPOINT_FIT_PRIOR_SD, LOWER, N_PARAMS, UPPER, WEAK_PARAMS, fit_frames,
                                       joints_of)
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions

GROUND_SD = GROUND_SIGMA_M
"""Default sd (m) of the refined body's lowest sole point above the ground z = 0 (module doc
"Ground contact"; the tracker's own ground-contact sd)."""

SOLES = tuple(JOINT_NAMES.index(f"{side}_{part}") for side in "lr" for part in ("heel", "mtp", "toe"))
"""The sole points (indices in ``JOINT_NAMES``) whose lowest is on the ground (``ground_sd``)."""

NEAR_M = 0.2
"""sd (m) of each refined joint's pull towards the MAP's (about the centroid; the centroid
across the viewing ray at NEAR_M / sqrt(J); along it ``DEPTH_SD``).
Before the depth term (the joints themselves pulled, the centroid along the ray too), measured
without the pull of the weak DOFs (AW, 300 particles, seed 0, rel mm at 0.15 / 0.2 / 0.3 / 0.5 m): walk 42.9 / 42.5 /
42.6 / 44.0, OpenSim 32.9 / 31.8 / 35.8 / 51.9, turning 47.5 / 47.3 / 47.2 / 46.9 (MAP: 56.4,
75.1, 62.4). With it (0.15 rad; 0.1 / 0.3 rad): 42.1 (42.5 / 42.0), 31.2 (32.0 / 31.6), 45.3 (45.0 /
46.2). Not better (measured, not used): a lowest-sole-on-the-ground term (then, with the centroid held
along the ray at 47 mm; with ``DEPTH_SD`` it is the default ``GROUND_SD``), a looser pull of
every joint along the camera's depth axis (OpenSim 52-66: the legs swap depth)."""

DEPTH_SD = 1.0
"""sd (m) of the refined centroid's pull towards the MAP's along the viewing ray, one camera
(module doc "Depth along the ray"; None in ``refine_path``: NEAR_M / sqrt(J) as across it).
Re-refining the filters' MAP paths of results/track/51e4676 (300 particles, seed 0, the
committed cases reproduced bit for bit first; interactive, /tmp scripts), abs / rel mm,
before -> 1.0 m: AW walk 45.2 / 34.4 -> 42.3 / 34.5, OpenSim 52.2 / 31.8 -> 40.0 / 35.7, turning
165.7 / 37.8 -> 51.0 / 37.3; kinematic walk 76.2 / 36.3 -> 46.1 / 36.4, OpenSim 38.9 / 31.3 -> 36.8
/ 30.3, turning 88.7 / 38.5 -> 52.8 / 38.4: both targets on all six. The turning AW's pelvis
along the ray (frames 30-190) +180 -> +11 mm, the OpenSim AW's +79 (filter) -> -47 mm (the
keypoints' optimum there is nearer: its markers sit elsewhere on the body, ``floors``). At
0.3 / 3.0 m: turning AW 80.6 / 37.4 and 51.1 / 37.3, OpenSim AW 38.5 / 35.3 and 40.2 / 35.7.
Without the centroid split (the pelvis instead of the centroid pulled at 1.0 m, the shape about
the pelvis): walk AW 43.4 / 37.2, turning AW 52.9 / 39.9 (the MAP's own pelvis error enters
every joint's pull). Chosen on these six cases (in-sample); on the occluded walks of seeds 0-3
(results/track/aa9b721, not used to choose it) the whole-clip absolute error is unchanged on
average (AW 75 vs 76 mm): the free depth follows each seed's keypoint noise."""

ACCEL = (0.005, 0.01, 0.05)
"""sd per 30-Hz frame^2 of the second differences of the pelvis position (m), the heading
(rad) and every other angle (rad): 4.5 m/s^2, 9 rad/s^2, 45 rad/s^2 (a swing knee reaches
~100-200 rad/s^2 briefly: the term smooths noise, it does not flatten the gait). Twice as
loose / tight (without the weak DOFs' pull; walk, OpenSim, turning rel mm; 42.5, 31.8, 47.3 at
these): 43.3 / 45.3, 31.4 / 34.9, 47.7 / 49.6."""

BALANCE_SD = 0.05
"""sd (m) of the stance ankle's lateral offset from the pelvis in single support (module doc).
Measured on the filters' MAP paths of results/track/ead8048 (300 particles, seed 0; each
refined again, interactive), rel mm AW walk / OpenSim / turning, kinematic the same, at
None / 0.02 / 0.03 / 0.05 / 0.08 / 0.12 m: AW 42.1 / 35.7 / 35.1 / 34.4 / 35.5 / 37.6, 31.2 /
36.0 / 34.3 / 31.8 / 30.4 / 30.4, 45.3 / 38.7 / 38.1 / 37.8 / 39.1 / 41.2; kinematic 43.8 / 37.3
/ 36.8 / 36.3 / 37.4 / 39.5, 39.7 / 35.7 / 34.0 / 31.3 / 32.3 / 35.4, 45.2 / 39.3 / 38.9 / 38.5 /
39.4 / 41.2. The walk AW's feet (ankle, heel, mtp, toe) 57.5 -> 41.4 mm, its absolute error
46.9 -> 45.2. With the truth's contacts instead of ``single_support`` (sd 0.03, across the hip line): 34.3; a stance
sole on the ground (sd 3 cm) and not sliding (0.1 m/s) with the truth's contacts, without
this term: 42.1 -> 41.1 (the feet's depth error is their lateral placement, not scatter
within a stance: the refined stance ankle's depth error has sd 5-20 mm within a stance)."""

STANCE_SPEED_M_S, STANCE_RISE_M = 1.2, 0.05
"""``single_support``: a stance foot's sole points move horizontally slower than this (m/s) and
its lowest one is within this (m) of the lower foot's. On the eight MAP paths of
results/track/ead8048 (seed 0; the truth's single support: a foot's lowest sole point within 3
cm of its lowest and slower than 0.3 m/s, the other not) it finds 144-160 frames of single
support on the 191-frame clips (truth 159; the wrong foot on 0-6 of them), 44-60 on the OpenSim
walk's 73 (truth 68, wrong foot 0)."""

MAX_ITERATIONS = 60
"""Levenberg-Marquardt steps at most (the walk's 191 frames: 7, < 1 s; without the pull of
the weak DOFs the nearly unobserved ones made it creep: ~50 steps, 3-9 s; without the
ankles' dorsiflexion in the pull: walk / OpenSim / turning rel 42.4 / 31.5 / 45.3 mm, 8 / 12 /
49 steps)."""


@dataclass(frozen=True)
class Refined:
    """The refined path: joints (T, 18, 3) m (``JOINT_NAMES``), parameters (T, N_PARAMS),
    the objective at the start and at each accepted step, and the steps taken."""

    joints: np.ndarray
    params: np.ndarray
    objective: tuple[float, ...]
    steps: int


class _Keypoints:
    """The keypoint likelihood's residuals for all frames at once: per camera the tracked
    joints' columns, usable keypoints (present, score >= the likelihood's minimum), their
    noise sd (px) and pixels (the same arithmetic as ``KeypointLikelihood._views``)."""

    def __init__(self, likelihood, n_frames: int):
        self.nu = float(likelihood.dof)
        self.views = []
        for kp, camera in likelihood.views:
            cols = [k for k, n in enumerate(kp.names) if n in JOINT_NAMES]
            ours = [JOINT_NAMES.index(kp.names[k]) for k in cols]
            score = np.asarray(kp.confidence[:n_frames], dtype=float)[:, cols]
            use = np.asarray(kp.present[:n_frames])[:, cols] & (score >= max(likelihood.min_confidence, 1e-12))
            sigma = np.where(use, likelihood.sigma_px / np.where(use, score, 1.0), 1.0)
            pixels = np.where(use[..., None], np.asarray(kp.positions[:n_frames], dtype=float)[:, cols], 0.0)
            self.views.append((camera, ours, use, sigma, pixels))

    def whitened(self, joints: np.ndarray) -> np.ndarray:
        """(T, m, R) residuals (projection - keypoint) / sd of joints (T, m, 18, 3); 0 where
        a keypoint is unusable; a joint behind the camera counts 1000 sd."""
        out = []
        for camera, ours, use, sigma, pixels in self.views:
            e = (camera.project(joints[:, :, ours]) - pixels[:, None]) / sigma[:, None, :, None]
            e = np.where(use[:, None, :, None], np.nan_to_num(e, nan=1e3), 0.0)
            out.append(e.reshape(e.shape[0], e.shape[1], -1))
        return np.concatenate(out, axis=2)


def accel_sd(fps: float, accel: Sequence[float] = ACCEL) -> np.ndarray:
    """(N_PARAMS,) sd of each parameter's second difference per frame at ``fps`` Hz."""
    position, heading, angle = accel
    s = np.full(N_PARAMS, float(angle))
    s[:3], s[3] = position, heading
    return s * (30.0 / fps) ** 2


def single_support(joints: np.ndarray, fps: float, speed_m_s: float = STANCE_SPEED_M_S,
                   rise_m: float = STANCE_RISE_M) -> np.ndarray:
    """(T, 2) bool [left, right]: that foot is the only stance foot of ``joints`` (T, 18, 3) m
    (world, z up) on that frame. A foot stands when the mean of its sole points (heel, mtp,
    toe) moves horizontally slower than ``speed_m_s`` (central differences at ``fps`` Hz) and
    its lowest sole point is within ``rise_m`` of the lower foot's; single support: one foot
    stands, the other does not."""
    joints = np.asarray(joints, dtype=float)
    soles = [[JOINT_NAMES.index(f"{side}_{part}") for part in ("heel", "mtp", "toe")] for side in "lr"]
    low = np.stack([joints[:, s, 2].min(axis=1) for s in soles], axis=1)
    if len(joints) < 2:
        return np.zeros((len(joints), 2), dtype=bool)
    speed = np.stack([np.linalg.norm(np.gradient(joints[:, s, :2].mean(axis=1), axis=0), axis=1) * fps
                      for s in soles], axis=1)
    stands = (speed < speed_m_s) & (low <= low.min(axis=1, keepdims=True) + rise_m)
    return stands & ~stands[:, ::-1]


def _lateral(rows: np.ndarray, X: np.ndarray, single: np.ndarray) -> np.ndarray:
    """(T, m, 2) horizontal offset (m) of each ankle from the pelvis across the heading of
    parameter rows (T, m, N_PARAMS) with joints X (T, m, 18, 3), 0 where that foot is not
    the single stance foot (``single`` (T, 2))."""
    left = np.stack([-np.sin(rows[..., 3]), np.cos(rows[..., 3])], axis=-1)
    ankles = X[:, :, [JOINT_NAMES.index("l_ankle"), JOINT_NAMES.index("r_ankle")], :2] - X[:, :, :1, :2]
    return np.where(single[:, None], np.einsum("tmkc,tmc->tmk", ankles, left), 0.0)


def refine_path(joints: np.ndarray, likelihood, dims: BodyDimensions, fps: float, near_m: float = NEAR_M,
                accel: Sequence[float] = ACCEL, max_iterations: int = MAX_ITERATIONS,
                start: np.ndarray | None = None, rest_sd: float = KEYPOINT_FIT_PRIOR_SD,
                balance_sd: float | None = BALANCE_SD, single: np.ndarray | None = None,
                depth_sd: float | None = DEPTH_SD, ground_sd: float | None = GROUND_SD) -> Refined:
    """The path (module doc) refined from the MAP ``joints`` (T, 18, 3) m (``JOINT_NAMES``
    order, the first T frames of ``likelihood``, a ``KeypointLikelihood``) with the body
    ``dims``; ``start``: parameters (T, N_PARAMS) to start from instead of the fit to
    ``joints``; ``rest_sd`` (rad): the out-of-plane DOFs' pull towards 0; ``balance_sd`` (m):
    the lateral balance term's sd (None: no such term), on the frames of ``single`` (T, 2) bool
    [left, right] (default ``single_support(joints, fps)``); ``depth_sd`` (m): the centroid's
    pull along the viewing ray with one camera (None, or several cameras: ``near_m`` /
    sqrt(J) as across it); ``ground_sd`` (m): the lowest sole point's height above the ground
    z = 0 pulled towards 0 on every frame with this sd (``ground_contact``'s term; None: no
    such term)."""
    joints = np.asarray(joints, dtype=float)
    T, n = len(joints), N_PARAMS
    if joints.shape[1:] != (len(JOINT_NAMES), 3):
        raise ValueError(f"joints must be (T, {len(JOINT_NAMES)}, 3) in JOINT_NAMES order, got {joints.shape}")
    if not near_m > 0 or not all(sd is None or sd > 0 for sd in (balance_sd, depth_sd, ground_sd)):
        raise ValueError(f"near_m, balance_sd, depth_sd and ground_sd must be > 0, got {near_m}, {balance_sd}, "
                         f"{depth_sd}, {ground_sd}")
    keypoints, nu = _Keypoints(likelihood, T), float(likelihood.dof)
    single = single_support(joints, fps) if single is None else np.asarray(single, dtype=bool).reshape(T, 2)
    P = fit_frames(joints, JOINT_NAMES, dims).params if start is None else np.array(start, dtype=float)
    P = np.clip(P, LOWER + 1e-9, UPPER - 1e-9)
    if T < 3:
        smooth = sp.csr_matrix((0, T * n))
    else:
        second = sp.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(T - 2, T))
        smooth = sp.kron(second, sp.diags(1.0 / accel_sd(fps, accel))).tocsr()
    StS = (smooth.T @ smooth).tocsr()
    rays = _rays(likelihood, joints) if depth_sd is not None else None
    centroid_sd = near_m / np.sqrt(joints.shape[1])

    def near_terms(X: np.ndarray) -> np.ndarray:  # (T, m, J, 3) -> (T, m, 3 J + 3): shape, centroid
        diff = X - joints[:, None]
        mean = diff.mean(axis=2)
        shape = ((diff - mean[:, :, None]) / near_m).reshape(T, X.shape[1], -1)
        if rays is None:
            return np.concatenate([shape, mean / centroid_sd], axis=2)
        along = np.einsum("tmc,tc->tm", mean, rays)
        across = mean - along[..., None] * rays[:, None]
        return np.concatenate([shape, across / centroid_sd, along[..., None] / depth_sd], axis=2)

    def terms(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # rows (T, m, n): keypoints, near
        X = joints_of(rows.reshape(-1, n), dims).reshape(T, rows.shape[1], -1, 3)
        pulls = [near_terms(X), rows[:, :, WEAK_PARAMS] / rest_sd]
        if balance_sd is not None:
            pulls.append(_lateral(rows, X, single) / balance_sd)
        if ground_sd is not None:
            pulls.append(X[:, :, list(SOLES), 2].min(axis=2)[..., None] / ground_sd)
        return keypoints.whitened(X), np.concatenate(pulls, axis=2)

    def objective(P: np.ndarray) -> float:
        e, near = terms(P[:, None])
        e2 = np.sum(e.reshape(T, -1, 2) ** 2, axis=-1)
        s = smooth @ P.ravel()
        return float(np.sum((nu + 2) / 2 * np.log1p(e2 / nu)) + 0.5 * np.sum(near ** 2) + 0.5 * s @ s)

    rows = np.repeat(np.arange(T * n).reshape(T, n, 1), n, axis=2).ravel()
    cols = np.repeat(np.arange(T * n).reshape(T, 1, n), n, axis=1).ravel()
    history, damping, steps = [objective(P)], 1e-3, 0
    for _ in range(max_iterations):
        h = np.sqrt(np.finfo(float).eps) * np.where(P >= 0, 1.0, -1.0) * np.maximum(1.0, np.abs(P))
        h = np.where((P + h > UPPER) | (P + h < LOWER), -h, h)
        points = np.concatenate([P[:, None], P[:, None] + h[:, :, None] * np.eye(n)[None]], axis=1)
        e, near = terms(points)
        weight = (nu + 2) / (nu + np.repeat(np.sum(e[:, 0].reshape(T, -1, 2) ** 2, axis=-1), 2, axis=1))
        f = np.concatenate([np.sqrt(weight)[:, None] * e, near], axis=2)  # (T, n + 1, M)
        jac_t = (f[:, 1:] - f[:, :1]) / h[:, :, None]  # (T, n, M): each frame's Jacobian, transposed
        H = sp.csr_matrix((np.einsum("tim,tjm->tij", jac_t, jac_t).ravel(), (rows, cols)), shape=(T * n,) * 2) + StS
        g = np.einsum("tim,tm->ti", jac_t, f[:, 0]).ravel() + StS @ P.ravel()
        diagonal = H.diagonal()
        accepted = False
        while damping <= 1e6:
            step = spl.spsolve((H + sp.diags(damping * diagonal + 1e-12)).tocsc(), -g)
            trial = np.clip(P + step.reshape(T, n), LOWER + 1e-9, UPPER - 1e-9)
            value = objective(trial)
            if value < history[-1]:
                P, accepted, damping, steps = trial, True, max(damping / 3, 1e-7), steps + 1
                history.append(value)
                break
            damping *= 10
        if not accepted or history[-2] - history[-1] < 1e-7 * abs(history[-1]):
            break
    return Refined(joints_of(P, dims), P, tuple(history), steps)


def _rays(likelihood, joints: np.ndarray) -> np.ndarray | None:
    """(T, 3) unit rays from the one camera's centre to the MAP's pelvis per frame (None with
    several cameras)."""
    if len(likelihood.views) != 1:
        return None
    rays = joints[:, JOINT_NAMES.index("pelvis")] - likelihood.views[0][1].center
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


def refined_path(prior, likelihood, path: np.ndarray) -> np.ndarray | None:
    """``map_refine.refine_path`` of the MAP ``path`` (T, J, 3) on the keypoints of
    ``likelihood`` (a ``KeypointLikelihood``, possibly inside ``GroundContact``) with the
    prior's body; None for any other likelihood or a body other than ``JOINT_NAMES``."""
    from problems.track.ground_contact import GroundContact
    from problems.track.likelihood_keypoints import KeypointLikelihood

    inner = likelihood.likelihood if isinstance(likelihood, GroundContact) else likelihood
    if not isinstance(inner, KeypointLikelihood) or tuple(prior.joint_names) != JOINT_NAMES:
        return None
    return refine_path(path, inner, prior.dims, float(prior.fps)).joints
