"""What the tracker observes: a keypoint file or a video, with its camera, turned into a
likelihood plus the ground track used to place the first frame (``initialise``).

Keypoints (FORMATS.md keypoint file): the robust Student-t keypoint likelihood of
``likelihood_keypoints`` with scale ``KEYPOINT_SIGMA_PX``; the camera from ``--camera`` or
else the file's ``/camera``.

Video: the image likelihood of ``likelihood_image`` with a background model fitted to
``BACKGROUND_FRAMES`` frames spread over the whole video (per-pixel median: a walking
person does not stay on a pixel) and one foreground mixture fitted to the pixels the
background model marks foreground in the first second (inside ``start_box`` if given),
used for every part: no pose is needed to build it (for the phase search of the start
state); ``with_part_models`` then refits per-part mixtures at the start pose. The person to track is the largest
foreground blob (inside ``start_box`` at frame 0), followed as the blob nearest the
previous one (within MAX_BLOB_JUMP_PX, at least 0.3 of the first blob's area). With
``start_box`` both image likelihoods (the start search's and the tracker's) get it as their
identity gate (``ImageLikelihood(follow_box=start_box)``: other people's pixels are not
explained by this person); without it, no gate.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from problems.mocap.keypoints import read_keypoints
from problems.mocap.plausibility import check_fps, check_keypoints
from problems.track.background import BackgroundModel, GaussianMixture, features
from problems.track.body_shape import BodyShape
from problems.track.camera import Camera, keypoints_camera, read_camera
from problems.track.initialise import ground_from_keypoints, ground_on_plane
from problems.track.interfaces import Likelihood

BACKGROUND_FRAMES = 25
VIDEO_SUFFIXES = (".avi", ".mp4", ".mov", ".mkv", ".m4v")
MAX_BLOB_JUMP_PX = 40.0
"""Largest move of the tracked blob's centroid between frames (px) when following it."""


class InputError(ValueError):
    """An input the tracker cannot use (one line)."""


@dataclass
class Observations:
    """A likelihood with its camera, frame rate (Hz), frame count and the ground points
    (T0, 2) m of the first frames; ``frames``/``masks`` for video (overlay, overlap)."""

    kind: str
    likelihood: Likelihood
    camera: Camera
    fps: float
    n_frames: int
    ground: np.ndarray
    source: str
    frames: object | None = None
    background: BackgroundModel | None = None
    keypoints: np.ndarray | None = None
    keypoint_names: tuple[str, ...] = ()
    start_box: tuple[float, float, float, float] | None = None
    """Video: the image box (u0, v0, u1, v1) px around the person on frame 0, or None."""


KEYPOINT_SIGMA_PX = 4.0
"""Scale (px) of the Student-t keypoint likelihood used by the tracker: the renders' detector
noise is 2 px / score, the body-model mismatch ~2.5 px (the representation floor, 31 mm at
8 m with f = 640 px). Without the annealed update 4 px lost the track on 3 of 3 seeds
(walk render, AW, 500 particles: N_eff of 1-10, a greedy filter) and 16 px was used; with it
(``pipeline.ANNEALING``) N_eff stays ~400 of 500 at 4 px."""


def load_keypoints(path: str | os.PathLike[str], camera_path: str | None, joint_names: Sequence[str],
                   sigma_px: float = KEYPOINT_SIGMA_PX) -> Observations:
    """Keypoint file + camera -> Observations (raises InputError and the readers' errors)."""
    from problems.track.likelihood_keypoints import KeypointLikelihood

    kp = read_keypoints(path)
    check_keypoints(kp, path)
    camera = keypoints_camera(kp, camera_path)
    if camera is None:
        raise InputError(f"{os.fspath(path)}: no /camera in the file; give --camera")
    if tuple(camera.image_size) != tuple(int(v) for v in kp.image_size):
        raise InputError(f"camera image size {camera.image_size} differs from the keypoints' {tuple(kp.image_size)}")
    common = [n for n in kp.names if n in joint_names]
    if len(common) < 4:
        raise InputError(f"{os.fspath(path)}: only {len(common)} keypoint names ({', '.join(common) or 'none'}) "
                         f"are joints of the tracker's body; need at least 4")
    likelihood = KeypointLikelihood([(kp, camera)], sigma_px=sigma_px)
    ground = ground_from_keypoints(np.asarray(kp.positions), kp.names, camera)
    return Observations("keypoints", likelihood, camera, float(kp.fps), kp.n_frames, ground,
                        source=f"keypoints {os.fspath(path)}", keypoints=np.asarray(kp.positions),
                        keypoint_names=tuple(kp.names))


def _blob(mask: np.ndarray, near: np.ndarray | None, box: Sequence[float] | None,
          min_area: float = 0.0) -> np.ndarray | None:
    """Pixel coordinates (y, x rows) of the chosen blob: largest in ``box``, else the one
    nearest ``near`` among those of at least ``min_area`` pixels."""
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if count < 2:
        return None
    areas = stats[1:, cv2.CC_STAT_AREA].astype(float)
    c = centroids[1:]
    if near is not None:
        distance = np.linalg.norm(c - near, axis=1)
        ok = (areas >= min_area) & (distance <= MAX_BLOB_JUMP_PX)
        if not ok.any():
            return None
        score = np.where(ok, -distance, -np.inf)
    else:
        score = areas.copy()
        if box is not None:
            x0, y0, x1, y1 = box
            inside = (c[:, 0] >= x0) & (c[:, 0] <= x1) & (c[:, 1] >= y0) & (c[:, 1] <= y1)
            if not inside.any():
                return None
            score[~inside] = -np.inf
    best = 1 + int(np.argmax(score))
    return np.argwhere(labels == best)


def person_ground(masks: Sequence[np.ndarray], camera: Camera, box: Sequence[float] | None) -> np.ndarray:
    """(T, 2) ground points (z = 0) under the tracked person's blob: its bottom centre."""
    out = np.full((len(masks), 2), np.nan)
    near, area = None, 0.0
    for k, mask in enumerate(masks):
        pix = _blob(mask, near, box, min_area=0.3 * area)
        if pix is None or len(pix) < 20:
            continue
        ys, xs = pix[:, 0], pix[:, 1]
        near, area = np.array([xs.mean(), ys.mean()]), float(len(pix)) if near is None else area
        bottom = ys.max()
        out[k] = ground_on_plane(camera, np.array([np.median(xs[ys >= bottom - 2]), float(bottom)]), np.array(0.0))[:2]
    return out


def load_video(path: str | os.PathLike[str], camera_path: str, joint_names: Sequence[str], height_m: float,
               start_box: Sequence[float] | None = None, fps: float | None = None) -> Observations:
    """Video file + camera file -> Observations with the image likelihood (module doc)."""
    from problems.track.likelihood_image import VideoFrames

    camera = read_camera(camera_path)
    frames = VideoFrames(path)
    rate = fps if fps is not None else frames.fps
    if not np.isfinite(rate) or rate <= 0:
        raise InputError(f"{os.fspath(path)}: the video has no frame rate; give --fps")
    check_fps(float(rate), path)
    return video_observations(frames, camera, joint_names, height_m, float(rate), start_box,
                              source=f"video {os.fspath(path)}")


def video_observations(frames, camera: Camera, joint_names: Sequence[str], height_m: float, fps: float,
                       start_box: Sequence[float] | None = None, source: str = "video") -> Observations:
    """``likelihood_image.VideoFrames`` + camera -> Observations (module doc)."""
    from problems.track.likelihood_image import ImageLikelihood

    if tuple(frames.image_size) != tuple(camera.image_size):
        raise InputError(f"video frames are {frames.image_size}, the camera's image_size is {camera.image_size}")
    n = frames.n_frames
    picks = np.unique(np.linspace(0, n - 1, min(BACKGROUND_FRAMES, n)).astype(int))
    background = BackgroundModel.fit([frames[int(k)].copy() for k in picks])
    first = [frames[k].copy() for k in range(min(n, max(3, int(round(fps)))))]
    masks = [background.foreground_mask(f) for f in first]
    box_mask = np.ones(masks[0].shape, bool)
    if start_box is not None:
        x0, y0, x1, y1 = (int(round(v)) for v in start_box)
        box_mask = np.zeros(masks[0].shape, bool)
        box_mask[max(y0, 0):y1, max(x0, 0):x1] = True
    pixels = np.concatenate([features(frame)[mask & box_mask] for frame, mask in zip(first, masks)])
    if len(pixels) < 100:
        raise InputError(f"{source}: fewer than 100 foreground pixels in the first second; no person to track")
    foreground = GaussianMixture.fit(pixels[:: max(1, len(pixels) // 50_000)])
    body = BodyShape(joint_names, height_m=height_m)
    box = None if start_box is None else tuple(float(v) for v in start_box)
    likelihood = ImageLikelihood(frames, camera, body, background, foreground, follow_box=box)
    ground = person_ground(masks, camera, start_box)
    return Observations("video", likelihood, camera, float(fps), n, ground, source=source,
                        frames=frames, background=background, start_box=box)


def with_part_models(obs: Observations, pose: np.ndarray, names: Sequence[str], height_m: float) -> Observations:
    """Video observations whose image likelihood has per-part foreground mixtures fitted at
    the start pose ``pose`` (J, 3) m on frame 0 (``likelihood_image.fit_foreground``): the
    generic mixture of ``video_observations`` does not rank the true pose first
    (track-vision's measurement), the per-part ones do; the identity gate of ``obs.start_box``
    kept. Keypoint observations: unchanged."""
    from problems.track.likelihood_image import ImageLikelihood, fit_foreground

    if obs.kind != "video":
        return obs
    body = BodyShape(names, height_m=height_m)
    foreground = fit_foreground([obs.frames[0]], [np.asarray(pose, float)], names, obs.camera, body, obs.background)
    likelihood = ImageLikelihood(obs.frames, obs.camera, body, obs.background, foreground, follow_box=obs.start_box)
    return Observations(obs.kind, likelihood, obs.camera, obs.fps, obs.n_frames, obs.ground, obs.source,
                        frames=obs.frames, background=obs.background, start_box=obs.start_box)
