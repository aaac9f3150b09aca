"""Step-heading refinement of a video track's MAP path (issue 13 item 6; not in the thesis).

Why: on the synthetic video renders the walker's MAP steps point 11-16 deg off the person's
(``results/track/video-6991a92/provenance.md``, session 9), which puts each stance heel 130-180
mm nearer the camera; the image likelihood is not biased in heading (the truth's pose turned
about its stance heel scores best at 0 deg, -257 log units at +15 deg over 15 frames), but the
particle set does not explore the heading (its propagated spread is ~2 deg): a search failure.
Here the search is done once, on the output path, where one candidate costs one pose per frame.

What: the MAP path's stance changes (heel strikes, :func:`strike_events`, plus frame 0) in
frame order; at each, the rest of the path (that frame to the end) is turned rigidly about the
vertical axis through the stance heel (its horizontal position on that frame, world frame, z
up) by the angle of a lattice (``SPAN_DEG`` either side in ``STEP_DEG`` steps) that maximises

    sum_{f = s}^{e} log p(image_f | joints_f(theta), joints_{f-1}(theta)) - theta^2 / (2 TURN_SD^2)

over the frames s (the strike) to e (the ``ahead``-th strike after it: with 1, the stance
about the pivot up to the frame the next heel lands, which the next turn, about that heel,
does not move; with 2 also the next stance), the tracker's own image likelihood (foreground,
background and the optical flow from the previous frame, turned with it). Greedy in time: a
strike's turn is chosen with the earlier ones applied. A turn about the stance heel keeps that
foot where it is, the body's shape and its step lengths: only where the later steps go changes.
Units: m, rad (deg in the constants), natural log units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from problems.track.interfaces import Likelihood

SPAN_DEG = 20.0
"""Largest turn tried at one stance change (deg, either side)."""
STEP_DEG = 2.5
"""Lattice step of the turns (deg)."""
AHEAD = 1
"""Strikes the scored window spans (1: to the next strike)."""
TURN_SD_DEG = 10.0
"""Gaussian prior sd of one stance change's turn (deg): the walker steps turn ~3 deg sd, the
turning walk's person ~9.5 deg a step."""
SWITCH_MARGIN_M = 0.01
"""A heel strike: the swing heel comes down below the stance heel by more than this (m). The
lower-heel rule has no global low level: a walker that sinks or falls (the turning walk's AW MAP
heels reach -0.33 m) does not hide the strikes before it (a percentile low level of each heel's
heights found 16, 52 and no right strike before 84 on that path; the truth's 14, 33, 52, 71)."""
HEELS = ("l_heel", "r_heel")
SHIFT_STEP_M = 0.05
"""Lattice step of the optional depth shifts (m)."""
SHIFT_RAMP = 5
"""Frames over which an optional depth shift is ramped in before its strike (the body
moves gradually to the new heel placement instead of jumping)."""


@dataclass(frozen=True)
class HeadingRefined:
    """The refined path (T, J, 3) m, and per stance change its frame, heel, chosen turn (deg),
    log-likelihood gain over no turn (prior term included) and depth shift along the ray (m,
    away from the camera positive; 0 without ``shift_span_m``)."""

    joints: np.ndarray
    frames: tuple[int, ...]
    heels: tuple[str, ...]
    turns_deg: tuple[float, ...]
    gains: tuple[float, ...]
    shifts_m: tuple[float, ...] = ()


def strike_events(joints: np.ndarray, names: Sequence[str], margin_m: float = SWITCH_MARGIN_M) -> list[tuple[int, str]]:
    """(frame, heel name) of every heel strike of a path (T, J, 3) m, in frame order, with
    (0, the lower heel) first: the stance heel is the lower one, and a strike is a frame on
    which the other heel comes down below it by more than ``margin_m`` (hysteresis)."""
    names = list(names)
    z = {heel: joints[:, names.index(heel), 2] for heel in HEELS}
    stance = min(HEELS, key=lambda h: z[h][0])
    events = [(0, stance)]
    for k in range(1, joints.shape[0]):
        other = HEELS[1 - HEELS.index(stance)]
        if z[other][k] < z[stance][k] - margin_m:
            stance = other
            events.append((k, stance))
    return events


def turned(joints: np.ndarray, pivot: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Joints (T, J, 3) m turned about the vertical axis through ``pivot`` (3,) m by each of
    ``angles`` (C,) rad (ccw seen from above): (C, T, J, 3)."""
    c, s = np.cos(angles)[:, None, None], np.sin(angles)[:, None, None]
    d = joints - pivot
    out = np.repeat(joints[None], len(angles), axis=0)
    out[..., 0] = pivot[0] + c * d[None, ..., 0] - s * d[None, ..., 1]
    out[..., 1] = pivot[1] + s * d[None, ..., 0] + c * d[None, ..., 1]
    return out


def _window_score(likelihood: Likelihood, path: np.ndarray, cand: np.ndarray, start: int, names: list[str]) -> np.ndarray:
    """(C,) summed log-likelihoods of candidate windows ``cand`` (C, W, J, 3) m of frames
    start..start+W-1; the frame before the window is ``path``'s (flow)."""
    score = np.zeros(cand.shape[0])
    for i in range(cand.shape[1]):
        f = start + i
        previous = None if f == 0 else (np.repeat(path[f - 1][None], len(cand), axis=0) if i == 0 else cand[:, i - 1])
        score += np.asarray(likelihood.log_likelihood(f, cand[:, i], names, previous=previous), float)
    return score


def refine_headings(joints: np.ndarray, likelihood: Likelihood, names: Sequence[str], span_deg: float = SPAN_DEG,
                    step_deg: float = STEP_DEG, turn_sd_deg: float = TURN_SD_DEG, ahead: int = AHEAD,
                    shift_span_m: float = 0.0, camera_center: np.ndarray | None = None) -> HeadingRefined:
    """The module doc's refinement of a MAP path ``joints`` (T, J, 3) m with ``likelihood``
    (``log_likelihood(frame, joints (N, J, 3), names, previous)`` -> (N,), e.g.
    ``ImageLikelihood``); the path is not changed where no turn beats 0. Experiment (off by
    default): ``shift_span_m`` > 0 first moves the rest of the path at each strike along the
    horizontal ray from ``camera_center`` (3,) m to the stance heel by the best of a lattice
    (-span..span in ``SHIFT_STEP_M``; ramped in over the ``SHIFT_RAMP`` frames before the
    strike, none at frame 0), scored over the same window, then turns it."""
    if shift_span_m > 0 and camera_center is None:
        raise ValueError("shift_span_m > 0 needs camera_center (the ray's origin)")
    path = np.array(joints, dtype=np.float64)
    names = list(names)
    n_frames = path.shape[0]
    angles = np.radians(np.arange(-span_deg, span_deg + 0.5 * step_deg, step_deg))
    prior = -0.5 * (angles / np.radians(turn_sd_deg)) ** 2
    zero = int(np.argmin(np.abs(angles)))
    events = strike_events(path, names)
    frames, heels, turns, gains, shifts = [], [], [], [], []
    for n, (start, heel) in enumerate(events):
        end = events[n + ahead][0] if n + ahead < len(events) else n_frames - 1
        shift = 0.0
        if shift_span_m > 0:
            shift = _shift(path, likelihood, names, start, end, heel, shift_span_m, camera_center)
        pivot = path[start, names.index(heel)] * [1.0, 1.0, 0.0]
        cand = turned(path[start:end + 1], pivot, angles)  # (C, W, J, 3)
        score = prior + _window_score(likelihood, path, cand, start, names)
        best = int(np.argmax(score))
        if best != zero:
            path[start:] = turned(path[start:], pivot, angles[best:best + 1])[0]
        frames.append(start)
        heels.append(heel)
        turns.append(float(np.degrees(angles[best])))
        gains.append(float(score[best] - score[zero]))
        shifts.append(shift)
    return HeadingRefined(path, tuple(frames), tuple(heels), tuple(turns), tuple(gains), tuple(shifts))


def _shift(path: np.ndarray, likelihood: Likelihood, names: list[str], start: int, end: int, heel: str, span_m: float,
           camera_center: np.ndarray) -> float:
    """``refine_headings``' optional depth shift at one strike, applied to ``path`` in place;
    returns the shift (m, away from the camera positive)."""
    ray = (path[start, names.index(heel)] - np.asarray(camera_center, float)) * [1.0, 1.0, 0.0]
    ray /= np.linalg.norm(ray)
    shifts = np.arange(-span_m, span_m + 0.5 * SHIFT_STEP_M, SHIFT_STEP_M)
    first = max(0, start - SHIFT_RAMP) if start > 0 else 0
    ramp = np.clip((np.arange(first, len(path)) - first + 1) / (start - first + 1), 0.0, 1.0)  # 1 from the strike
    moved = path[first:end + 1][None] + shifts[:, None, None, None] * (ramp[:end + 1 - first, None, None] * ray)
    best = float(shifts[int(np.argmax(_window_score(likelihood, path, moved, first, names)))])
    path[first:] += best * ramp[:, None, None] * ray
    return best

