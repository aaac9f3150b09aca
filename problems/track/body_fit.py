"""The tracker's segment lengths fitted to the first second of 2D keypoints (issue 13 item 6:
"limb lengths from the keypoints").

Why: the tracker's body has de Leva fractions of a stature estimated from the head keypoint
(``initialise.stature_from_keypoints``, 2-3 % short on the renders: the head keypoint is
not the crown). A body of the wrong size is placed at the wrong depth to match its image
(2 % is 17 cm at 8 m), and wrong proportions bend the legs to reach the keypoints. Measured
on the shared walk (kinematic prior, 200 particles, 2 s): de Leva lengths 207 / 93 mm abs /
rel, lengths fitted to the 3D truth 111 / 69 mm. In one calibrated view the scale is
observable because a sole is on the known ground plane (z = 0): the foot pixel fixes the
foot's depth, so the body's size.

``fit_lengths``: alternating least squares on ``frames`` (``keypoint_body``: 10 frames
spread over the first second): the poses given the lengths (``pose_fit3d.fit_keypoints``: reprojection x
score / sigma, a sole on the ground, weak out-of-plane DOFs; each warm-started from the
last), then the 12 lengths given the poses: reprojection residuals and sole heights of all
those frames, and log(length / start length) / ``LENGTH_PRIOR_SD`` (the lengths a side
view barely sees, hip and shoulder width, stay near de Leva's). Lengths are
``BodyDimensions`` fields in m, parametrised by their logarithm (so > 0).
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np
from scipy.optimize import least_squares

from problems.track.pose_fit3d import fit_keypoints, joints_of
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions

LENGTH_PRIOR_SD = 0.15
"""sd of log(length / de Leva length): a person's segments are within ~15 % of the fractions."""
FIELDS = tuple(f.name for f in dataclasses.fields(BodyDimensions))


def fit_lengths(pixels: np.ndarray, scores: np.ndarray, names: Sequence[str], camera, dims: BodyDimensions,
                start: np.ndarray, frames: Sequence[int], rounds: int = 3, sigma_px: float = 4.0,
                ground_sigma_m: float = 0.03) -> tuple[BodyDimensions, np.ndarray]:
    """(fitted lengths, poses (len(frames), N_PARAMS)) from keypoints ``pixels`` (T, K, 2) px
    with ``scores`` (T, K) of ``camera``, starting at ``dims`` and the pose ``start`` of
    frame ``frames[0]`` (module doc)."""
    frames = [int(f) for f in frames]
    ours = [JOINT_NAMES.index(n) if n in JOINT_NAMES else -1 for n in names]
    keep = [k for k, o in enumerate(ours) if o >= 0]
    cols = [ours[k] for k in keep]
    uv = np.asarray(pixels, float)[frames][:, keep]  # (F, K, 2)
    weight = np.asarray(scores, float)[frames][:, keep] / sigma_px
    ok = np.all(np.isfinite(uv), axis=-1) & (np.asarray(scores, float)[frames][:, keep] > 0.05)
    soles = [JOINT_NAMES.index(n) for n in JOINT_NAMES if n[2:] in ("heel", "mtp", "toe")]
    log0 = np.log([getattr(dims, f) for f in FIELDS])
    current = dims
    poses = np.zeros((len(frames), len(start)))
    for _ in range(rounds):
        p = start
        for i, f in enumerate(frames):
            p, _ = fit_keypoints(pixels[f], scores[f], names, camera, current, p, sigma_px=sigma_px,
                                 ground_sigma_m=ground_sigma_m)
            poses[i] = p
        start = poses[0]

        def residual(u: np.ndarray) -> np.ndarray:
            j = joints_of(poses, BodyDimensions(*np.exp(u)))
            r = (camera.project(j[:, cols]) - uv) * weight[..., None]
            r = np.where(ok[..., None] & np.isfinite(r), r, 0.0)
            return np.concatenate([r.ravel(), np.min(j[:, soles, 2], axis=1) / ground_sigma_m,
                                   (u - log0) / LENGTH_PRIOR_SD])

        u = least_squares(residual, np.log([getattr(current, f) for f in FIELDS]), loss="soft_l1", f_scale=3.0).x
        current = BodyDimensions(*np.exp(u))
    return current, poses


def keypoint_body(prior, obs, guess, seconds: float = 1.0, n_frames: int = 10) -> tuple[BodyDimensions, float]:
    """(lengths, stature m) fitted (``fit_lengths``) to ``n_frames`` frames evenly spread over
    the first ``seconds`` of the keypoint observations ``obs`` (``inputs.Observations``), started at
    ``prior``'s body and the ground line ``guess`` (``initialise.Guess``). The stature is
    the fitted hip-to-sole length / ``LEG_FRACTION_OF_HEIGHT`` (the walkers' Froude scale)."""
    from problems.track.pose_fit3d import N_PARAMS, fit_first_frame
    from problems.track.priors.similarity import LEG_FRACTION_OF_HEIGHT

    kp, camera = obs.likelihood.views[0]
    pixels, scores = np.asarray(kp.positions, float), np.asarray(kp.confidence, float)
    dims = prior.dims
    p0 = np.zeros(N_PARAMS)
    p0[:2], p0[3] = guess.position, guess.heading
    p0[2] = 0.95 * (dims.thigh + dims.shank + dims.ankle_height)
    p0[12:14] = 0.1
    start = fit_first_frame(pixels, scores, kp.names, camera, dims, p0)
    span = max(2, min(len(pixels), int(round(seconds * obs.fps))))
    frames = np.unique(np.linspace(0, span - 1, min(n_frames, span)).round().astype(int))
    fitted, _ = fit_lengths(pixels, scores, kp.names, camera, dims, start, frames)
    return fitted, (fitted.thigh + fitted.shank + fitted.ankle_height) / LEG_FRACTION_OF_HEIGHT
