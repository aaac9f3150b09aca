"""The tracker's first-frame state, from the observations alone (never from a 3D truth).

Procedure (documented in the README "Tracking" section):

1. Ground track: in every frame of the first ``seconds`` s, the lowest detected foot point
   in the image (heel, toe tip or ball of the foot: on the ground at z = 0; ankle:
   ``ANKLE_HEIGHT_M`` above it) is back-projected through the calibrated camera onto its
   plane: that frame's ground point (x, y) m. For video, the ground point is the bottom
   centre of the person's foreground blob (``inputs.person_ground``). The stature is the
   height of the head keypoint above the ground points (``stature_from_keypoints``).
2. A straight line fitted by least squares to the ground points against time gives the
   start position (the line at frame 0), the heading (direction of travel, rad ccw from
   world x) and the speed (km/h, clipped to the gait tables' 3..7 km/h).
3. Gait phase and stance leg: for each of ``PHASES`` phases of the step and either stance
   leg, one particle is built with the prior's ``initial`` at these values and scored by
   the likelihood of frame 0 (analysis by synthesis) at its best ground offset within
   +-``START_REACH_M`` of the line's start; the best triple (phase, leg, offset) is kept.
4. The N particles are drawn around it with the spreads of ``Spread`` (the thesis's "large
   variance about a coarse mean state").
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from problems.track.camera import Camera
from problems.track.interfaces import Likelihood, MotionPrior, ParticleState

ANKLE_HEIGHT_M = 0.08
GROUND_JOINTS = MappingProxyType({"l_heel": 0.0, "r_heel": 0.0, "l_toe": 0.0, "r_toe": 0.0, "l_mtp": 0.0, "r_mtp": 0.0,
                                  "l_ankle": ANKLE_HEIGHT_M, "r_ankle": ANKLE_HEIGHT_M})
PHASES = 8
START_REACH_M = 0.4
"""Half-width (m) of the square of ground offsets each start candidate is scored over."""
START_STEPS = 9
"""Grid points per axis of that square (9 x 9 = 81 bodies per candidate, 0.1 m apart)."""
KEYPOINT_START_REACH_M = 0.0
"""The reach for keypoints (``start_reach``): their start is the body fitted to the first
frames (``keypoint_start``), anchored at the guess; the searched offset did not help there
(AW, 300 particles, first 100 frames, abs / rel mm, reach 0.4 / 0, seeds 0 / 1: walk 71 / 51,
86 / 49 and 105 / 53, 103 / 53; turning walk 123 / 55, 86 / 52 and 133 / 56 both)."""


def start_reach(kind: str) -> float:
    """``best_phase``'s reach (m) for observations of ``kind`` ("keypoints" or "video")."""
    return KEYPOINT_START_REACH_M if kind == "keypoints" else START_REACH_M
SPEED_RANGE_KMH = (3.0, 7.0)


class InitialisationError(ValueError):
    """The observations do not allow a start state (one line)."""


@dataclass(frozen=True)
class Guess:
    """Coarse start: ground point (x, y) m, heading rad, speed km/h, phase 0..1, stance leg."""

    position: tuple[float, float]
    heading: float
    speed_kmh: float
    phase: float = 0.0
    stance_left: bool = True


@dataclass(frozen=True)
class Spread:
    """Standard deviations of the initial particle set about the guess."""

    position_m: float = 0.10
    heading_rad: float = 0.10
    speed_kmh: float = 0.5
    step_m: float = 0.05


def ground_on_plane(camera: Camera, pixels: np.ndarray, height: np.ndarray) -> np.ndarray:
    """World points (..., 3) where the rays through ``pixels`` (..., 2) meet z = ``height``."""
    d = camera.ray(pixels)
    c = camera.center
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (height - c[2]) / d[..., 2]
    s = np.where(s > 0, s, np.nan)  # in front of the camera only
    return c + s[..., None] * d


def ground_from_keypoints(positions: np.ndarray, names: Sequence[str], camera: Camera) -> np.ndarray:
    """(T, 2) ground points (x, y) m from keypoints (T, J, 2) px: the lowest detected foot
    point in the image (largest pixel y: the stance foot, on the ground) back-projected onto
    its plane; NaN without a foot point. (The mean of all foot points would lift the
    estimate: a swinging foot back-projected to the ground lands metres away in a side view.)"""
    cols = [j for j, n in enumerate(names) if n in GROUND_JOINTS]
    if not cols:
        raise InitialisationError("the keypoints have no foot points (heels, toes, mtp or ankles) to place the body")
    heights = np.array([GROUND_JOINTS[names[j]] for j in cols])
    feet = positions[:, cols]  # (T, F, 2)
    v = np.where(np.isfinite(feet[..., 1]), feet[..., 1], -np.inf)
    lowest = np.argmax(v, axis=1)
    rows = np.arange(len(feet))
    points = ground_on_plane(camera, feet[rows, lowest], heights[lowest])
    return np.where(np.isfinite(v[rows, lowest])[:, None], points[:, :2], np.nan)


def stature_from_keypoints(positions: np.ndarray, names: Sequence[str], camera: Camera,
                           ground: np.ndarray) -> float:
    """Height (m) of the ``head`` keypoint above the ground points (T, 2): the point of the
    vertical through each ground point nearest to the head's viewing ray; median over frames.
    NaN without head keypoints."""
    if "head" not in names:
        return float("nan")
    head = positions[:, list(names).index("head")]
    ok = np.all(np.isfinite(head), axis=1) & np.all(np.isfinite(ground), axis=1)
    if not ok.any():
        return float("nan")
    d = camera.ray(head[ok])
    c = camera.center
    base = np.concatenate([ground[ok], np.zeros((ok.sum(), 1))], axis=1)
    up = np.array([0.0, 0.0, 1.0])
    # closest points between the rays c + s d and the verticals base + h up
    w0 = c - base
    b = d @ up
    denom = 1.0 - b * b
    h = (w0 @ up - b * np.einsum("ij,ij->i", w0, d)) / np.where(denom > 1e-9, denom, np.nan)
    return float(np.nanmedian(h))


def walking_line(ground: np.ndarray, fps: float, seconds: float = 1.0) -> Guess:
    """Least-squares straight line through the first ``seconds`` of ground points (T, 2)."""
    n = min(len(ground), max(2, int(round(seconds * fps))))
    t = np.arange(n) / fps
    ok = np.all(np.isfinite(ground[:n]), axis=1)
    if ok.sum() < 2:
        raise InitialisationError(f"fewer than 2 frames with a ground point in the first {seconds:g} s")
    A = np.stack([np.ones(ok.sum()), t[ok]], axis=1)
    coef, *_ = np.linalg.lstsq(A, ground[:n][ok], rcond=None)
    start, velocity = coef[0], coef[1]
    speed = float(np.clip(np.linalg.norm(velocity) * 3.6, *SPEED_RANGE_KMH))
    return Guess(position=(float(start[0]), float(start[1])),
                 heading=float(np.arctan2(velocity[1], velocity[0])), speed_kmh=speed)


def _initial(prior: MotionPrior, n: int, rng: np.random.Generator, guess: Guess, spread: Spread,
             extra: Mapping[str, Any]) -> ParticleState:
    return prior.initial(n, rng, position=guess.position, heading=guess.heading, speed_kmh=guess.speed_kmh,
                         phase=guess.phase, stance_left=guess.stance_left, position_sd=spread.position_m,
                         heading_sd=spread.heading_rad, speed_sd=spread.speed_kmh, step_sd=spread.step_m, **extra)


def best_phase(prior: MotionPrior, likelihood: Likelihood, guess: Guess, rng: np.random.Generator,
               phases: int = PHASES, extra: Mapping[str, Any] | None = None, reach_m: float = START_REACH_M,
               steps: int = START_STEPS) -> Guess:
    """The guess with the (phase, stance leg) whose noise-free particle best explains frame 0,
    each candidate scored at its best ground offset: its body moved over a ``steps`` x ``steps``
    grid of (x, y) offsets within +-``reach_m`` m of the walking line's start (one likelihood
    call of ``steps**2`` bodies per candidate). The returned position carries the best offset.

    Why the offsets: the walking line's start point is off by 0.1-0.5 m, and at a fixed point a
    one-frame side view barely tells the stance leg from the swing leg (a body with swapped legs
    at the wrong place can outscore the right one there); each candidate at its own best place
    is told apart (track-video's ``heading_check --start-reach``, results/track/video-*).
    ``reach_m = 0`` or ``steps = 1``: the candidates at the walking line's point only."""
    if steps < 1 or not reach_m >= 0:
        raise ValueError(f"best_phase needs steps >= 1 and reach_m >= 0, got {steps}, {reach_m}")
    axis = np.linspace(-reach_m, reach_m, steps) if steps > 1 and reach_m > 0 else np.zeros(1)
    offsets = np.stack(np.meshgrid(axis, axis), -1).reshape(-1, 2)
    shift = np.concatenate([offsets, np.zeros((len(offsets), 1))], axis=1)
    best, best_score = guess, -np.inf
    for stance_left in (True, False):
        for phase in np.arange(phases) / phases:
            g = Guess(guess.position, guess.heading, guess.speed_kmh, float(phase), stance_left)
            joints = np.asarray(prior.joints(_initial(prior, 1, rng, g, Spread(0.0, 0.0, 0.0, 0.0), extra or {})))
            scores = np.asarray(likelihood.log_likelihood(0, joints + shift[:, None], prior.joint_names), float)
            k = int(np.argmax(scores))
            if scores[k] > best_score:
                position = (guess.position[0] + float(offsets[k, 0]), guess.position[1] + float(offsets[k, 1]))
                best, best_score = Guess(position, guess.heading, guess.speed_kmh, float(phase), stance_left), scores[k]
    return best


def initial_sampler(prior: MotionPrior, guess: Guess, spread: Spread = Spread(),
                    extra: Mapping[str, Any] | None = None) -> Callable[[int, np.random.Generator], ParticleState]:
    """``initial_state(n, rng)`` for ``pipeline.TrackerModel``: N particles about ``guess``."""
    return lambda n, rng: _initial(prior, n, rng, guess, spread, extra or {})


def start_pose(prior: MotionPrior, guess: Guess, rng: np.random.Generator,
               extra: Mapping[str, Any] | None = None) -> np.ndarray:
    """World joints (J, 3) m of the noise-free particle of ``guess``."""
    return np.asarray(prior.joints(_initial(prior, 1, rng, guess, Spread(0.0, 0.0, 0.0, 0.0), extra or {}))[0])


STEP_LENGTH_OF_HEIGHT = 0.41
"""Step length (m) per metre of stature assumed at the start (0.66 m for 1.62 m)."""


def keypoint_start(prior: MotionPrior, keypoints: np.ndarray, scores: np.ndarray, names: Sequence[str],
                   camera: Camera, guess: Guess, height_m: float) -> np.ndarray:
    """World joints (J, 3) m (``prior.joint_names``) of the tracker's body fitted to the first
    frames' keypoints (``pose_fit3d.fit_first_frame``: reprojection, a sole on the ground,
    weak out-of-plane DOFs), started at the ground line's position and heading."""
    from problems.track.pose_fit3d import N_PARAMS, fit_first_frame, joints_of

    dims = prior.dims
    p0 = np.zeros(N_PARAMS)
    p0[:2], p0[3] = guess.position, guess.heading
    p0[2] = 0.95 * (dims.thigh + dims.shank + dims.ankle_height)
    p0[12:14] = 0.1
    params = fit_first_frame(np.asarray(keypoints, float), np.asarray(scores, float), names, camera, dims, p0)
    return joints_of(params, dims)[0]


def pose_sampler(prior: MotionPrior, pose: np.ndarray, guess: Guess, height_m: float, spread: Spread = Spread(),
                 extra: Mapping[str, Any] | None = None) -> Callable[[int, np.random.Generator], ParticleState]:
    """``initial_state(n, rng)``: N particles from the 3D pose ``pose`` (J, 3) through the
    prior's ``initial_from_pose`` (walker phase matched to the thighs), at the guess's speed."""
    step = STEP_LENGTH_OF_HEIGHT * height_m
    return lambda n, rng: prior.initial_from_pose(
        pose, prior.joint_names, n, rng, speed_kmh=guess.speed_kmh, step_length=step,
        position_sd=0.5 * spread.position_m, heading_sd=spread.heading_rad, speed_sd=spread.speed_kmh,
        step_sd=spread.step_m, **(extra or {}))


def start_sampler(prior: MotionPrior, obs, guess: Guess, height_m: float, extra: Mapping[str, Any] | None = None
                  ) -> Callable[[int, np.random.Generator], ParticleState]:
    """The tracker's initial sampler for ``inputs.Observations``: keypoints start from the
    body fitted to the first frames (``keypoint_start``, ``pose_sampler``); video from the
    phase-searched ``guess`` (``initial_sampler``)."""
    if obs.keypoints is None:
        return initial_sampler(prior, guess, Spread(), extra)
    kp, _ = obs.likelihood.views[0]
    pose = keypoint_start(prior, np.asarray(kp.positions), np.asarray(kp.confidence), kp.names, obs.camera,
                          guess, height_m)
    return pose_sampler(prior, pose, guess, height_m, Spread(), extra)
