"""The outlier gate of the kinematic fit: observations that break the body's rigid links.

The loss bounds an outlier's pull but does not remove it (at the default
  scale a 0.3 m outlier pulls like a 1.2 cm residual), and where only one joint moves a
  point nothing resists: a wrist outlier bends the arm towards it. So before the fit,
  observations that break the body's rigid links (:func:`rigid_links`: e.g. hip-knee, or
  any pair of lumbar, neck, head and shoulders) by more than ``gate`` = 5 cm (plus 5 robust
  standard deviations of that link in the file) are dropped, and points with at most one
  link (wrists) also where they jump by more than 15 cm (plus 5 robust standard
  deviations) against their neighbouring frames (:func:`inconsistent_points`, which says
  how the blame is assigned; :attr:`PoseFit.rejected`). On the synthetic test (2 % of the
  points moved by 0.3 m) it catches all of them; on the shared data files it rejects
  nothing. ``gate=None`` turns it off.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from dynamics.body3d import Body3D
from problems.mocap.motion import Motion

GATE_M = 0.05
"""Outlier gate (m): a rigid link may change its length by this much (plus 5 robust
standard deviations) before its points are suspected (:func:`inconsistent_points`)."""


def rigid_links(body: Body3D) -> tuple[tuple[str, str], ...]:
    """Pairs of landmarks whose distance the body keeps constant: the landmarks of each
    segment together with those at its children's origins (e.g. the thorax holds lumbar,
    neck, head and both shoulders; the foot ankle, heel, toe and mtp)."""
    sk = body.skeleton
    groups: dict[str, list[str]] = {s.name: [] for s in sk.segments}
    for point in sk.landmarks:
        groups[point.segment].append(point.name)
        parent = sk.segment(point.segment).parent
        if parent is not None and not np.any(point.position):
            groups[parent].append(point.name)
    return tuple((a, b) for names in groups.values() for i, a in enumerate(names) for b in names[i + 1:])


def inconsistent_points(motion: Motion, links: Sequence[tuple[str, str]], gate: float = GATE_M) -> np.ndarray:
    """(T, J) bool: observations that break the rigid ``links`` (:func:`rigid_links`).

    A link is broken in a frame when its length differs from its median over the file by
    more than ``gate`` + 5 x its robust spread (1.4826 MAD), so a link that the recording
    does not hold rigid (e.g. a sliding knee centre, a head on its own neck joint) gets a
    wider gate. The points of each frame are then blamed, until no broken link remains:

    1. a point with two or more broken links that are most of its links (an elbow off by
       0.3 m breaks shoulder-elbow and elbow-wrist) is rejected (the one with the largest
       fraction first) and its links are removed;
    2. a broken link left alone is blamed on the endpoint that jumps most against its
       neighbouring frames (``|y_t - (y_{t-1} + y_{t+1}) / 2|``, one-sided at gaps, both
       endpoints when neither can be compared), since a point displaced along the sphere
       around one neighbour breaks only its other link.

    A point with at most one link in the file (a wrist) can be displaced without breaking
    it, and nothing else in the body moves it; it is also rejected where its jump
    ``|y_t - (y_{t-1} + y_{t+1}) / 2|`` (both neighbours present, not rejected) exceeds
    ``3 gate`` + 5 x the robust spread of its jumps over the file, and is the largest of
    the three frames (the neighbours of a jump jump half as much). The DeepMimic clips'
    largest wrist jump (a seam of the looped run, 12 cm at 30 Hz) passes.
    """
    index = {n: j for j, n in enumerate(motion.names)}
    pairs = [(index[a], index[b]) for a, b in links if a in index and b in index]
    T, J = motion.n_frames, len(motion.names)
    rejected = np.zeros((T, J), bool)
    if not pairs:
        return rejected
    P = motion.positions
    ia, ib = np.array(pairs).T
    length = np.linalg.norm(P[:, ia] - P[:, ib], axis=2)  # (T, L), NaN where a point is missing
    seen = np.isfinite(length)
    keep = seen.any(axis=0)
    med = np.full(len(pairs), np.nan)
    spread = np.zeros(len(pairs))
    med[keep] = np.nanmedian(length[:, keep], axis=0)
    spread[keep] = 1.4826 * np.nanmedian(np.abs(length[:, keep] - med[keep]), axis=0)
    with np.errstate(invalid="ignore"):
        broken = seen & (np.abs(length - med) > gate + 5 * spread)
    for t in np.flatnonzero(broken.any(axis=1)):
        alive, bad = seen[t].copy(), broken[t].copy()

        def drop(points):
            nonlocal alive, bad
            rejected[t, points] = True
            gone = np.isin(ia, points) | np.isin(ib, points)
            alive &= ~gone
            bad &= ~gone

        while bad.any():
            total = np.bincount(ia[alive], minlength=J) + np.bincount(ib[alive], minlength=J)
            nbad = np.bincount(ia[bad], minlength=J) + np.bincount(ib[bad], minlength=J)
            fraction = nbad / np.maximum(total, 1)
            decisive = (nbad >= 2) & (fraction > 0.5)
            if decisive.any():
                key = np.where(decisive, fraction + 1e-3 * nbad, -1.0)
                drop([int(np.argmax(key))])
                continue
            link = int(np.flatnonzero(bad)[0])
            ja, jb = int(ia[link]), int(ib[link])
            jumps = [_jump(P, t, ja), _jump(P, t, jb)]
            if not np.isfinite(jumps).any() or jumps[0] == jumps[1]:
                drop([ja, jb])
            else:
                drop([(ja, jb)[int(np.nanargmax(np.nan_to_num(jumps, nan=-1.0)))]])
    degree = np.bincount(ia, minlength=J) + np.bincount(ib, minlength=J)
    for j in np.flatnonzero(degree <= 1):
        rejected[:, j] |= _temporal_outliers(np.where(rejected[:, j, None], np.nan, P[:, j]), 3 * gate)
    return rejected


def _temporal_outliers(y: np.ndarray, gate: float) -> np.ndarray:
    """(T,) bool: frames of one point's track ``y`` (T, 3) whose two-sided jump exceeds
    ``gate`` + 5 robust standard deviations of the jumps and is a local maximum, found
    repeatedly (the track without the frames found so far) until none is left."""
    y = y.copy()
    out = np.zeros(len(y), bool)
    threshold = None
    while len(y) >= 3:
        jump = np.full(len(y), np.nan)
        jump[1:-1] = np.linalg.norm(y[1:-1] - 0.5 * (y[:-2] + y[2:]), axis=1)
        ok = np.isfinite(jump)
        if threshold is None:
            if not ok.any():
                break
            threshold = gate + 5 * 1.4826 * np.median(np.abs(jump[ok] - np.median(jump[ok])))
        padded = np.concatenate([[-1.0], np.nan_to_num(jump, nan=-1.0), [-1.0]])
        peak = ok & (jump > threshold) & (padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:])
        if not peak.any():
            break
        out |= peak
        y[peak] = np.nan
    return out


def _jump(P: np.ndarray, t: int, j: int) -> float:
    """How far joint j at frame t is from its neighbours: |y_t - mean(y_{t-1}, y_{t+1})|
    over the neighbours present (NaN if none)."""
    near = [P[k, j] for k in (t - 1, t + 1) if 0 <= k < len(P) and np.isfinite(P[k, j, 0])]
    return float(np.linalg.norm(P[t, j] - np.mean(near, axis=0))) if near else math.nan


def without_observations(motion: Motion, rejected: np.ndarray) -> Motion:
    """``motion`` with the ``rejected`` observations missing."""
    if not rejected.any():
        return motion
    positions = np.where(rejected[:, :, None], np.nan, motion.positions)
    return Motion(motion.fps, motion.up, motion.source, motion.names, positions,
                  np.where(rejected, 0.0, motion.confidence), motion.subject,
                  root_relative=motion.root_relative)
