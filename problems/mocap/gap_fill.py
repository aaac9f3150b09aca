"""Whole-foot gaps of a kinematic fit filled from the other leg (not in the thesis).

Where a track has none of one foot's joints (ankle, heel, toe, mtp) for a run of frames, the
fit (:func:`problems.mocap.kinematic_fit.fit_motion`) knows that leg's thigh (hip and knee are
observed) but not its knee, ankle flexion and ankle pronation angles: its smoothness term
interpolates them across the gap from its edges. A gap over a swing then keeps the knee as
straight as at toe-off and heel strike (corpus case deepmimic_walk-global, left foot 1.17-1.73
s, the 3 Hz fit of the smoother: the knee bent back to its -20 deg bound, the lowest heel / toe / mtp
point under the ground at 1.17-1.60 s, down to 104 mm, while the clean swing lifts it 121 mm; the smoother then drags that foot
along the plane, the skate target's worst case).

:func:`fill_gaps` fits again with those three hinges in each gap pulled (``kinematic_fit``'s pose
targets, as firmly as data would hold them) towards the OTHER leg's, and its hip's twist
(``HIP_TARGET``) towards the other hip's mirrored, at the lag where the two
knees' angles correlate best over the frames where both feet are observed (:func:`leg_lag`: half
a stride in a walk or run, none in a two-footed jump). In an alternating gait each leg lags the
other by half a stride, so when the other leg's frames at t - L leave the clip, those at t + L
are used. The three hinges are mirror images on the two sides (``dynamics.body3d.skeleton``:
knee +y of the thigh, flexion -y of the shank, pronation +x left / -x right: the same value is
the same motion on either foot), so values are copied as they are. Everything observed keeps
its data term: in a gap no landmark below the knee has data, and the knee's own position
depends on the hip only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynamics.body3d import Body3D
from problems.mocap.kinematic_fit import PoseFit, fit_motion
from problems.mocap.motion import Motion

FOOT_JOINTS = ("ankle", "heel", "toe", "mtp")
"""A foot is missing in a frame when none of these of its joints is observed."""
LOWER_LEG = ("knee", "ankle_flex", "ankle_pron")
"""The hinges a whole-foot gap leaves unobserved (a side's prefix added)."""
MIN_GAP_S = 0.1
"""s: shorter runs (a dropped frame or two) are left to the fit's interpolation."""
MAX_LAG_S = 1.5
"""s: the largest lag searched between the two legs."""
MIN_OVERLAP_FRACTION = 0.4
"""A lag counts only if both feet are observed in at least this fraction of the clip's frames
at it (t on one leg, t - lag on the other)."""
MIN_CORRELATION = 0.8
"""The two knees' correlation at the lag below which a gap is left as the fit has it."""
HIP_TARGET = 0.01
"""Weight of the hip quaternion's target (the other hip's, mirrored) relative to the data's
stiffness: the thigh's direction is observed (hip and knee), its twist about its own axis is not
in a gap, and with the knee bent the twist turns the plane the shank swings in; at 1 % of the
data's stiffness the target sets that twist and moves the observed direction by about 1 %."""
MIRROR = np.array([1.0, -1.0, 1.0, -1.0])
"""(w, x, y, z) -> (w, -x, y, -z): a rotation reflected in the body's sagittal x-z plane."""


@dataclass(frozen=True)
class FilledGap:
    """One filled gap: ``side`` ("l"/"r"), frames ``first`` to ``stop`` (exclusive), filled from
    the other leg's frames ``lag`` earlier, whose knee angle correlates with this leg's by
    ``correlation`` at that lag (:func:`leg_lag`)."""

    side: str
    first: int
    stop: int
    lag: int
    correlation: float


def foot_observed(names: tuple[str, ...] | list[str], weights: np.ndarray, side: str) -> np.ndarray:
    """(T,) bool: some of the ``side`` foot's joints (``FOOT_JOINTS``) has a positive weight;
    ``weights`` (T, J) in the order of ``names``. All False when the file has none of them."""
    cols = [k for k, n in enumerate(names) if n in {f"{side}_{j}" for j in FOOT_JOINTS}]
    if not cols:
        return np.zeros(len(weights), bool)
    return np.any(weights[:, cols] > 0, axis=1)


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, stop) of each maximal run of True in ``mask`` (stop exclusive)."""
    edges = np.diff(np.r_[0, np.asarray(mask, int), 0])
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def hinge_columns(body: Body3D, side: str) -> list[int]:
    """Indices in ``q`` of the ``side`` leg's ``LOWER_LEG`` hinges."""
    c = body.coordinates
    return [c.q_index(f"{side}_{h}").start for h in LOWER_LEG]


def leg_lag(a: np.ndarray, seen_a: np.ndarray, b: np.ndarray, seen_b: np.ndarray,
            fps: float) -> tuple[int, float] | None:
    """(L, r): the lag in frames (|L| <= ``MAX_LAG_S``) maximising the correlation r of knee
    angle a (T,) at t with knee angle b (T,) at t - L over the frames where both are observed
    (``seen_a``, ``seen_b``), among lags with at least ``MIN_OVERLAP_FRACTION`` of the frames
    (ties: the smaller |L|); None when no lag has that overlap."""
    T = len(a)
    best = None
    for lag in sorted(range(-int(MAX_LAG_S * fps), int(MAX_LAG_S * fps) + 1), key=abs):
        t = np.arange(max(0, lag), min(T, T + lag))
        both = t[seen_a[t] & seen_b[t - lag]]
        if len(both) < max(3, MIN_OVERLAP_FRACTION * T) or np.std(a[both]) == 0 or np.std(b[both - lag]) == 0:
            continue
        r = float(np.corrcoef(a[both], b[both - lag])[0, 1])
        if best is None or r > best[1] + 1e-12:
            best = (lag, r)
    return best


def gap_targets(body: Body3D, q: np.ndarray, names: tuple[str, ...] | list[str], weights: np.ndarray,
                fps: float) -> tuple[np.ndarray, np.ndarray, list[FilledGap]]:
    """Pose targets of the whole-foot gaps of the poses ``q`` (T, n_q) (module docstring):
    (weights (T, n_q): 1 on a filled gap's three hinges, ``HIP_TARGET`` on its hip quaternion,
    else 0; target poses (T, n_q); the filled gaps). ``weights`` (T, J): the observations' (0 where missing), in ``names``' order.
    A gap is not filled when it is shorter than ``MIN_GAP_S``, touches the clip's first or last
    frame, the knees correlate below ``MIN_CORRELATION`` at the best lag, or the other leg's
    frames at t - L and at t + L both leave the clip or meet its own gap of ``MIN_GAP_S``."""
    q = np.asarray(q, float)
    T = len(q)
    seen = {s: foot_observed(names, weights, s) for s in "lr"}
    cols = {s: hinge_columns(body, s) for s in "lr"}
    u, target = np.zeros_like(q), q.copy()
    filled = []
    for side, other in (("l", "r"), ("r", "l")):
        other_long = np.zeros(T, bool)
        for a, b in runs(~seen[other]):
            if b - a >= MIN_GAP_S * fps:
                other_long[a:b] = True
        found = leg_lag(q[:, cols[side][0]], seen[side], q[:, cols[other][0]], seen[other], fps)
        if found is None or found[1] < MIN_CORRELATION:
            continue
        for a, b in runs(~seen[side]):
            if b - a < MIN_GAP_S * fps or a == 0 or b == T:
                continue
            for lag in dict.fromkeys((found[0], -found[0])):
                src = np.arange(a, b) - lag
                if src[0] >= 0 and src[-1] < T and not other_long[src].any():
                    u[a:b, cols[side]] = 1.0
                    target[a:b, cols[side]] = q[src][:, cols[other]]
                    hip, hip_other = (body.coordinates.q_index(f"{s}_hip") for s in (side, other))
                    mirrored = q[src, hip_other] * MIRROR
                    sign = np.where(np.sum(mirrored * q[a:b, hip], axis=1) < 0, -1.0, 1.0)
                    u[a:b, hip] = HIP_TARGET
                    target[a:b, hip] = mirrored * sign[:, None]
                    filled.append(FilledGap(side, a, b, lag, found[1]))
                    break
    return u, target, filled


def fill_gaps(motion: Motion, fit: PoseFit, smoothness: float) -> tuple[PoseFit, list[FilledGap]]:
    """``fit`` (of ``motion`` at ``smoothness`` s, :func:`fit_motion`) fitted again with its
    whole-foot gaps' lower-leg hinges pulled to the other leg's (:func:`gap_targets`), started
    from ``fit`` with those targets in place; (``fit`` itself, []) when no gap is filled."""
    weights = np.where(motion.present, motion.confidence, 0.0)
    if fit.rejected is not None:
        weights = np.where(fit.rejected, 0.0, weights)
    u, target, filled = gap_targets(fit.body, fit.q, motion.names, weights, motion.fps)
    if not filled:
        return fit, []
    guess = np.where(u > 0, target, fit.q)
    return fit_motion(motion, fit.lengths, smoothness=smoothness, guess=guess, targets=(u, target)), filled
