"""The synthetic clips the tracker is evaluated on (``evaluation``), with their 3D truth,
and the HumanEva errors against that truth.

Clips: the shared walk (tests/data/deepmimic_walk.h5, 30 Hz), the OpenSim walk
(tests/data/opensim_gait2354_walk.h5, 60 Hz) and a turning walk: the shared walk bent
onto a circular arc of radius ``TURN_RADIUS_M`` (``turning_walk``: each frame is moved
rigidly so that its pelvis, at distance s along the straight path, lands at arc length s,
rotated by the arc's heading s / R; body lengths are kept exactly, a stance foot slides
by at most (foot-to-pelvis distance) x (heading change over a stance), ~3 cm here).
Each clip is rendered by ``render`` from ``render.default_camera`` (side view, 640x480)
as noisy keypoints (2 px / score, 5 % dropout) and as video (shaded parts, textured
background, sensor noise 3 grey levels) (``observations``); the occlusion case hides the
legs (a box over the projected knees and feet, ``leg_box``) for ``OCCLUSION_S`` s from
``OCCLUSION_START_S`` s.

Metrics (HumanEva, ``joint_errors``): the mean over the joints common to the tracker's body
and the truth of the 3D distance (mm), per frame: absolute, and pelvis-relative (both
skeletons translated to their pelvis).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Sequence

import numpy as np

from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.track.camera import Camera
from problems.track.inputs import KEYPOINT_SIGMA_PX, Observations, video_observations

DATA = Path(__file__).resolve().parents[2] / "tests" / "data"
CLIPS = MappingProxyType({"walk": DATA / "deepmimic_walk.h5", "opensim_walk": DATA / "opensim_gait2354_walk.h5"})
TURN_RADIUS_M = 4.0
OCCLUSION_START_S, OCCLUSION_S = 1.0, 0.5


def turning_walk(motion: Motion, radius_m: float = TURN_RADIUS_M) -> Motion:
    """The motion bent onto a left-turning arc of radius ``radius_m`` (module doc)."""
    X = np.asarray(motion.positions if motion.reference_positions is None else motion.reference_positions)
    pelvis = X[:, motion.names.index("pelvis")]
    travel = pelvis[-1, :2] - pelvis[0, :2]
    forward = np.r_[travel / np.linalg.norm(travel), 0.0]
    left = np.cross([0.0, 0.0, 1.0], forward)
    s = (pelvis - pelvis[0]) @ forward  # distance along the path (m)
    theta = s / radius_m
    out = np.empty_like(X)
    for k in range(len(X)):
        c, sn = np.cos(theta[k]), np.sin(theta[k])
        f_k, l_k = c * forward + sn * left, -sn * forward + c * left
        local = X[k] - pelvis[k]
        rel = np.stack([local @ forward, local @ left, local[:, 2]], axis=1)
        arc = pelvis[0] + radius_m * (sn * forward + (1 - c) * left)
        arc[2] = pelvis[k, 2]
        arc = arc + ((pelvis[k] - pelvis[0]) @ left) * l_k
        out[k] = arc + rel[:, :1] * f_k + rel[:, 1:2] * l_k + rel[:, 2:3] * np.array([0.0, 0.0, 1.0])
    return replace(motion, positions=out, reference_positions=None,
                   source=f"{motion.source} bent onto a {radius_m:g} m arc (problems.track.synthetic_clips.turning_walk)")


def joint_errors(est: np.ndarray, est_names: Sequence[str], truth: np.ndarray,
                 truth_names: Sequence[str]) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """Per-frame mean joint errors (T,) mm, absolute and pelvis-relative, over the common joints."""
    common = tuple(n for n in est_names if n in truth_names)
    if "pelvis" not in common:
        raise ValueError("both skeletons need a pelvis")
    a = est[:, [list(est_names).index(n) for n in common]]
    b = truth[:len(est), [list(truth_names).index(n) for n in common]]
    p = common.index("pelvis")
    absolute = np.nanmean(np.linalg.norm(a - b, axis=-1), axis=1) * 1000
    relative = np.nanmean(np.linalg.norm((a - a[:, p:p + 1]) - (b - b[:, p:p + 1]), axis=-1), axis=1) * 1000
    return absolute, relative, common


def per_joint_rel_mm(est: np.ndarray, est_names: Sequence[str], truth: np.ndarray,
                     truth_names: Sequence[str]) -> dict[str, float]:
    """Mean pelvis-relative error (mm) of each common joint over the frames (``joint_errors``'
    terms before the mean over joints: the split of its pelvis-relative error)."""
    common = [n for n in est_names if n in truth_names]
    a = est[:, [list(est_names).index(n) for n in common]]
    b = truth[:len(est), [list(truth_names).index(n) for n in common]]
    p = common.index("pelvis")
    e = np.linalg.norm((a - a[:, p:p + 1]) - (b - b[:, p:p + 1]), axis=-1)
    return {n: round(float(v) * 1000, 1) for n, v in zip(common, np.nanmean(e, axis=0))}


@dataclass(frozen=True)
class Clip:
    """A motion to render, its camera and an optional leg occlusion (frames)."""

    name: str
    motion: Motion
    camera: Camera
    occlusion: tuple[int, int] | None = None


def make_clip(name: str, occlude: bool = False) -> Clip:
    from problems.track.render import default_camera

    base = read_motion(CLIPS["walk" if name == "turning_walk" else name])
    motion = turning_walk(base) if name == "turning_walk" else base
    camera = default_camera(motion)
    occlusion = None
    if occlude:
        start = int(round(OCCLUSION_START_S * motion.fps))
        occlusion = (start, start + int(round(OCCLUSION_S * motion.fps)))
    return Clip(name + ("_occluded" if occlude else ""), motion, camera, occlusion)


def leg_box(clip: Clip) -> tuple[float, float, float, float]:
    """Image box (px) over the projected knees and feet during the occlusion, 10 px margin."""
    legs = [j for j, n in enumerate(clip.motion.names) if n[2:] in ("knee", "ankle", "heel", "toe", "mtp")]
    a, b = clip.occlusion
    uv = clip.camera.project(np.asarray(clip.motion.positions)[a:b, legs]).reshape(-1, 2)
    lo, hi = np.nanmin(uv, axis=0) - 10, np.nanmax(uv, axis=0) + 10
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


def observations(clip: Clip, kind: str, joint_names: Sequence[str], seed: int,
                 sigma_px: float = KEYPOINT_SIGMA_PX) -> Observations:
    """The clip rendered as keypoints or video, as the tracker would read them."""
    from problems.track.initialise import ground_from_keypoints
    from problems.track.likelihood_image import VideoFrames
    from problems.track.likelihood_keypoints import KeypointLikelihood
    from problems.track.render import Occluder, render_frames, render_keypoints

    rng = np.random.default_rng(seed)
    occ = None if clip.occlusion is None else Occluder(leg_box(clip), *clip.occlusion)
    if kind == "keypoints":
        kp = render_keypoints(clip.motion, clip.camera, rng, occluder=occ)
        return Observations("keypoints", KeypointLikelihood([(kp, clip.camera)], sigma_px=sigma_px),
                            clip.camera, kp.fps, kp.n_frames,
                            ground_from_keypoints(np.asarray(kp.positions), kp.names, clip.camera), clip.name,
                            keypoints=np.asarray(kp.positions), keypoint_names=tuple(kp.names))
    frames = VideoFrames(list(render_frames(clip.motion, clip.camera, rng, occluder=occ)))
    return video_observations(frames, clip.camera, joint_names, clip.motion.subject.height_m, clip.motion.fps,
                              source=clip.name)
