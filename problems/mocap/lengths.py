"""Segment lengths and body dimensions of the 12-part body from a motion file's joints,
and the body of the file's subject built with them.

Segment lengths (:func:`estimate_lengths`) come from the data: medians over frames of the
distances between the joints that define them in the body (``dynamics.body3d.skeleton``),
left and right averaged because the body is symmetric:

=================  ==========================================================================
key                from
=================  ==========================================================================
thigh, shank       hip-knee, knee-ankle
upper_arm, forearm shoulder-elbow, elbow-wrist
hip_width          l_hip-r_hip
lower_trunk        pelvis (or the hip midpoint)-lumbar
thorax: mid_trunk  a rigid least-squares fit (:func:`_thorax`) of the body's thorax
+ upper_trunk,     landmarks (lumbar; neck at height mid + upper; head head_neck above it;
head_neck,         shoulders shoulder_width apart, shoulder_drop below the neck) to the
shoulder_drop,     data's median thorax shape; mid/upper split in de Leva's proportion (the
shoulder_width     landmarks only see the sum); drop >= 1 mm. Needs lumbar and both
                   shoulders; otherwise lumbar-neck, neck-head (or lumbar-head split in de
                   Leva's proportion) and l_shoulder-r_shoulder
(no lumbar)        ``trunk`` = pelvis-neck (rescales the three trunk parts), head_neck
foot               heel-toe (de Leva's foot is heel-toe tip); without a toe, heel-mtp / 0.72
ankle_height       with a height in the file and a head: the ankle height that makes the body
                   (with the other lengths) as tall as the subject, stature being sole to
                   vertex standing upright (the OpenSim file's shoe markers sit 4-8 cm above
                   the floor; this puts its sole 2.2 cm lower than the foot points can);
                   without, the foot length times Drillis & Contini's ratio 0.039 / 0.152
                   (ankle height / foot length). Either way at least the foot points say:
                   at rest on the ground (slow, low, heel-toe line near horizontal) the foot
                   is taken to be flat, its sole perpendicular to ``up``, and the sole is as
                   deep below the ankle as the deepest of heel, toe and mtp there and as the
                   ankle's distance from the heel-toe line. On a noisy foot
                   (``RIGID_FOOT_MAX_SPREAD``) the ankle height is the larger of Drillis &
                   Contini's and the deepest rest depth (no stature, no line distance: see
                   "Noise"). The file's foot points need not
                   be on the sole (shoe markers, the metatarsophalangeal joint centre)
heel_height,       heights of those landmarks above that sole at rest (>= 0); without them
toe_height,        the sole would follow points that sit above it and float above the
mtp_height         ground
=================  ==========================================================================

Noise. Tracked or corrupted joints carry noise of a few centimetres per coordinate, and
the length of a noisy vector is biased upwards: with isotropic noise of variance s^2 per
coordinate (both points together), |a - b| = L + n_par + |n_perp|^2 / (2 L) + ..., so its
median is about L + ln 2 s^2 / L (+4 mm on a 40 cm thigh at 5 cm, +30 to +70 mm on the
10 cm pelvis-lumbar distance at the 2-5 cm of the smoothing corpus). Its spread over the
frames measures s (a rigid distance does not change; the noise along it does), so every
distance is corrected as ``sqrt(median^2 - 2 s^2)`` with s = 1.4826 MAD of the distance
over the frames (:func:`_unbiased_distance`; 2 s^2 is the mean of |n_perp|^2; for the
ankle's distance from the heel-toe line, a 2-D distance, s^2). On clean rigid data s = 0
and the median is kept exactly; simulated at 5 cm noise the bias drops from 23 to 6 mm at
10 cm, 12 to 1 mm at 20 cm and 6 to 0.1 mm at 40 cm. The
frames where the foot rests are chosen, and the foot points' depths below the ankle
measured, on tracks smoothed by a centred moving mean of :data:`REST_SMOOTH_HALF_WINDOW_S`
either side, so that the choice (slowest, lowest, flattest frames) depends less on where
the noise happens to point. On a noisy foot the rest frames are not chosen by the ankle's
height: choosing the frames where the ankle's noise points down biases every depth
(ankle - point) low (smoothing corpus, 4 world-frame clips x seeds 0-4, noisy - clean depth
mean heel / toe / mtp -20 / -11 / -12 mm with the height band, -7 / -3 / -1 without; the
ankle's speed, the other test, is uncorrelated with its noise's value), and the ankle height
is not the stature's, which sums the noise of every length of the chain (ankle height noisy
- clean, the 8 corpus clips x seeds 0-2: RMS 21.6 mm by stature, 12.5 by the deepest depth;
the smoother's start planes: ``results/smooth_feet/a23bf18/``).

``hand`` and ``foot_width`` cannot be seen in joint centres and keep their de Leva /
default values, as does any key whose joints the file lacks. Conventions of the data that
differ from the body's stay as fit residuals (:attr:`PoseFit.joint_rms` reports them):
OpenSim's heel and toe are shoe markers 4-8 cm above the floor (the landmark heights
above absorb that), and its shoulders are
acromion markers 6 cm behind the lumbar-head line, which the rigid thorax cannot match
together with the head; DeepMimic's shoulders sit 2 cm above its neck joint (the body
needs them below: the thorax fit raises the neck instead), its ``mtp`` is at mid height of
the foot box rather than on the sole, and its ankle is a ball joint (the body's has 2 DOF).
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from dynamics.anthropometry import parse_sex, segment_parameters
from dynamics.body3d import Body3D, BodyParams
from dynamics.body3d.skeleton import FOOT_HEEL_X, FOOT_MTP_X, build_skeleton
from problems.mocap.joint_geometry import axis_frames, joint_track, unit
from problems.mocap.motion import Motion

ANKLE_HEIGHT_PER_FOOT = 0.039 / 0.152
"""Ankle height over foot length, Drillis & Contini (both as fractions of body height)."""
MAX_ANKLE_HEIGHT_PER_FOOT = 0.6
"""An ankle height from the stature above this many foot lengths (a wrong height in the
file, a stooped chain of measured lengths) is not believed."""
REST_PERCENTILE = 25.0
REST_HEIGHT_BAND = 0.02  # m above the ankle's lowest height
REST_MAX_TILT = math.radians(20.0)
"""Frames whose ankle speed is in this lowest percentile count as the foot at rest."""
MAD_TO_STD = 1.4826
"""Standard deviation of a normal distribution per unit of median absolute deviation."""
RIGID_FOOT_MAX_SPREAD = 0.01
"""m: a foot whose heel-toe distance (rigid) spreads more than this over the frames (1.4826
MAD, mean of the sides) is NOISY (the smoothing corpus's 2-5 cm correlated noise: 30-66 mm;
0.0 on the clean clips and on the converted trc/c3d/bvh files): its rest frames are chosen
without the height band and its ankle height is the larger of Drillis & Contini's and the
deepest rest depth (module docstring, "Noise"). The ankle's distance from the heel-toe line
(a median of 3-7 cm noise on a 5 cm distance) sets no floor there: whole
deepmimic_walk-global, 95 mm against 51 clean. On a shod foot this puts the deepest marker
on the sole: the OpenSim walk's ankle height 71-84 mm (corpus seeds 0-4) against the clean
clip's 96 by stature (its shoe markers); the smoother's OpenSim stance peaks lose 15.8 / 17.6 ->
23.0 / 21.4 % by it, which a23bf18's rule gives back at the same code
(``results/smooth_feet/97023ed/lengths_ab.txt``; with FootTerms.sigma_dforce 0.5 since 53f68c3
they are 7.3 / 7.1 %, ``git show b5d6b48:results/smooth/53f68c3-60hz/metrics.md``,
6.1 / 2.0 % in ``git show 944fe46:results/smooth/e826a78-60hz/metrics.md``, 8.4 / 7.3 % in
``git show cf92e2c:results/smooth/822e4d7-60hz/metrics.md``, 3.3 / 6.1 % in
``git show dec74f1:results/smooth/8eca87a-60hz/metrics.md`` and, with sigma_dforce 0.45 since
1b1d205, 0.8 / 6.2 % in ``results/smooth/1b1d205-60hz``); no statistic of the noisy track tried tells
the shod foot apart (``shod_detectors.txt`` there)."""
REST_SMOOTH_HALF_WINDOW_S = 0.1
"""Half-width (s) of the centred moving mean of the tracks the rest frames are chosen on."""
MIN_DROP_M = 0.001
"""Smallest shoulder drop below the neck (m); ``BodyParams`` needs a positive one."""


def _median(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else None


def centred_mean(x: np.ndarray, half: int) -> np.ndarray:
    """Centred moving mean along axis 0 over ``half`` frames either side, ignoring NaN
    (a frame whose window holds no finite value stays NaN); the window is cut at the ends."""
    x = np.asarray(x, dtype=np.float64)
    ok = np.isfinite(x)
    filled = np.where(ok, x, 0.0)
    zero = np.zeros((1,) + x.shape[1:])
    s = np.concatenate([zero, np.cumsum(filled, axis=0)])
    n = np.concatenate([zero, np.cumsum(ok, axis=0)])
    T = x.shape[0]
    lo = np.clip(np.arange(T) - half, 0, T)
    hi = np.clip(np.arange(T) + half + 1, 0, T)
    count = n[hi] - n[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, (s[hi] - s[lo]) / count, np.nan)


def _frames(motion: Motion, seconds: float) -> int:
    """Frames in ``seconds`` (at least 1 unless ``seconds`` is 0: no smoothing)."""
    return 0 if seconds == 0 else max(1, int(round(seconds * motion.fps)))


def _unbiased_distance(d: np.ndarray, dimensions: int = 3) -> float | None:
    """Median of the distances ``d`` (T,) over the frames, less the noise bias (module
    docstring, "Noise"): sqrt(median^2 - c s^2), s = 1.4826 MAD(d), c = 2 for a 3-D
    distance, 1 for a 2-D one (never below half the median). None without a finite value."""
    d = d[np.isfinite(d)]
    if not d.size:
        return None
    median = float(np.median(d))
    s = MAD_TO_STD * float(np.median(np.abs(d - median)))
    c = 2.0 if dimensions == 3 else 1.0
    return math.sqrt(max(median ** 2 - c * s ** 2, 0.25 * median ** 2))


def _distance(motion: Motion, a: str, b: str) -> float | None:
    return _unbiased_distance(np.linalg.norm(joint_track(motion, a) - joint_track(motion, b), axis=1))


def _sides(motion: Motion, a: str, b: str) -> float | None:
    """Mean over the sides present of the median distance l_a-l_b and r_a-r_b."""
    found = [d for side in "lr" if (d := _distance(motion, f"{side}_{a}", f"{side}_{b}")) is not None]
    return float(np.mean(found)) if found else None


def _foot_spread(motion: Motion) -> float | None:
    """Mean over the sides present of the spread (1.4826 MAD over the frames, m) of the
    heel-toe distance, a rigid one: 0 on clean data, the noise's size on a noisy track."""
    found = []
    for side in "lr":
        if f"{side}_heel" in motion.names and f"{side}_toe" in motion.names:
            d = np.linalg.norm(joint_track(motion, f"{side}_heel") - joint_track(motion, f"{side}_toe"), axis=1)
            d = d[np.isfinite(d)]
            if d.size:
                found.append(MAD_TO_STD * float(np.median(np.abs(d - np.median(d)))))
    return float(np.mean(found)) if found else None


def _line_distance(motion: Motion, side: str, a: str, b: str) -> float | None:
    """Median distance of the ankle from the line through joints a and b."""
    ankle, pa, pb = (joint_track(motion, f"{side}_{n}") for n in ("ankle", a, b))
    u = unit(pb - pa)
    rel = ankle - pa
    perp = rel - np.sum(rel * u, axis=1, keepdims=True) * u
    return _unbiased_distance(np.linalg.norm(perp, axis=1), dimensions=2)


def _rigid_fit(shape: Mapping[str, np.ndarray], model, x0: Sequence[float],
               lower: Sequence[float], upper: Sequence[float]) -> np.ndarray:
    """Parameters x of ``model(x) -> {name: (3,) point}`` whose points, rotated by the best
    rotation about the origin, are closest (least squares) to ``shape``'s points."""
    names = list(shape)
    data = np.array([shape[n] for n in names])

    def residual(z: np.ndarray) -> np.ndarray:
        points = model(z[3:])
        R = Rotation.from_rotvec(z[:3]).as_matrix()
        return (np.array([points[n] for n in names]) @ R.T - data).ravel()

    inf = np.full(3, np.inf)
    x0 = np.clip(np.asarray(x0, float), np.asarray(lower) + 1e-9, np.asarray(upper) - 1e-9)
    result = least_squares(residual, np.concatenate([np.zeros(3), x0]), method="trf",
                           bounds=(np.concatenate([-inf, lower]), np.concatenate([inf, upper])),
                           xtol=1e-12, ftol=1e-12, gtol=1e-12)
    return result.x[3:]


def _thorax(motion: Motion, neck_fraction: float) -> dict[str, float | None] | None:
    """Thorax dimensions from a rigid fit of the body's thorax landmarks (lumbar at the
    origin, neck at height zn, head at zn + head_neck, shoulders at (0, +-w/2, zn - drop))
    to the data's median thorax shape (each frame in the frame of its shoulder line and its
    lumbar-neck, else lumbar-head, direction). Needs lumbar, both shoulders and the neck or
    the head; returns {"neck": zn, "head_neck", "shoulder_drop", "shoulder_width"} (drop at
    least ``MIN_DROP_M``; without a neck, zn is ``neck_fraction`` of the lumbar-head height,
    raised if needed to keep the shoulders ``MIN_DROP_M`` below it)."""
    names = ("lumbar", "neck", "head", "l_shoulder", "r_shoulder")
    P = {n: joint_track(motion, n) for n in names}
    top = np.where(np.isnan(P["neck"]), P["head"], P["neck"])
    R = axis_frames(P["l_shoulder"] - P["r_shoulder"], top - P["lumbar"])
    shape = {}
    for n in names:
        local = np.einsum("tji,tj->ti", R, P[n] - P["lumbar"])
        ok = np.all(np.isfinite(local), axis=1)
        if ok.any():
            shape[n] = np.median(local[ok], axis=0)
    if not {"l_shoulder", "r_shoulder"} <= set(shape) or not {"neck", "head"} & set(shape):
        return None
    up = lambda z: np.array([0.0, 0.0, z])  # noqa: E731
    side = lambda w, z: (np.array([0.0, w / 2, z]), np.array([0.0, -w / 2, z]))  # noqa: E731
    w0 = float(shape["l_shoulder"][1] - shape["r_shoulder"][1])
    s0 = float(0.5 * (shape["l_shoulder"][2] + shape["r_shoulder"][2]))
    if "neck" in shape:
        zn0 = float(shape["neck"][2])
        hn0 = float(shape["head"][2]) - zn0 if "head" in shape else 0.1

        def model(x):
            zn, hn, drop, w = x
            ls, rs = side(w, zn - drop)
            return {"lumbar": up(0), "neck": up(zn), "head": up(zn + hn), "l_shoulder": ls, "r_shoulder": rs}

        zn, hn, drop, w = _rigid_fit(shape, model, [zn0, max(hn0, 0.01), zn0 - s0, w0],
                                     [1e-3, 1e-3, MIN_DROP_M, 1e-3], [np.inf] * 4)
        return {"neck": zn, "head_neck": hn if "head" in shape else None, "shoulder_drop": drop,
                "shoulder_width": w}

    def model(x):
        height, shoulder, w = x
        ls, rs = side(w, shoulder)
        return {"lumbar": up(0), "head": up(height), "l_shoulder": ls, "r_shoulder": rs}

    height, shoulder, w = _rigid_fit(shape, model, [float(shape["head"][2]), s0, w0],
                                     [1e-3, -np.inf, 1e-3], [np.inf] * 3)
    zn = min(max(neck_fraction * height, shoulder + MIN_DROP_M), height - MIN_DROP_M)
    return {"neck": zn, "head_neck": height - zn, "shoulder_drop": max(zn - shoulder, MIN_DROP_M),
            "shoulder_width": w}


def estimate_lengths(motion: Motion) -> dict[str, float]:
    """Segment lengths and body dimensions (``BodyParams.lengths`` keys, m) that the file's
    joints determine; the module docstring lists which joints define which key. Keys the
    file cannot tell are left out (the body then uses de Leva / the defaults)."""
    out: dict[str, float] = {}

    def put(key: str, value: float | None) -> None:
        if value is not None and math.isfinite(value) and value > 0:
            out[key] = float(value)

    for key, (a, b) in {"thigh": ("hip", "knee"), "shank": ("knee", "ankle"),
                        "upper_arm": ("shoulder", "elbow"), "forearm": ("elbow", "wrist")}.items():
        put(key, _sides(motion, a, b))
    put("hip_width", _distance(motion, "l_hip", "r_hip"))

    subject = motion.subject
    nominal = segment_parameters(subject.height_m, subject.mass_kg, parse_sex(subject.sex))
    mid0, up0, hn0 = (nominal[k].length for k in ("mid_trunk", "upper_trunk", "head_neck"))
    lower = _distance(motion, "pelvis", "lumbar")
    if lower is None:
        put("trunk", _distance(motion, "pelvis", "neck"))
        put("head_neck", _distance(motion, "neck", "head"))
        thorax = None
    else:
        put("lower_trunk", lower)
        thorax = _thorax(motion, (mid0 + up0) / (mid0 + up0 + hn0))
        if thorax is None:  # no shoulder line: distances alone
            zn, hn = _distance(motion, "lumbar", "neck"), _distance(motion, "neck", "head")
            if zn is None and (lumbar_head := _distance(motion, "lumbar", "head")) is not None:
                zn, hn = lumbar_head * (mid0 + up0) / (mid0 + up0 + hn0), lumbar_head * hn0 / (mid0 + up0 + hn0)
            thorax = {"neck": zn, "head_neck": hn}
        zn = thorax.pop("neck")
        if zn is not None:
            put("mid_trunk", zn * mid0 / (mid0 + up0))
            put("upper_trunk", zn * up0 / (mid0 + up0))
        for key, value in thorax.items():
            put(key, value)
    if "shoulder_width" not in out:
        put("shoulder_width", _distance(motion, "l_shoulder", "r_shoulder"))

    foot = _sides(motion, "heel", "toe")
    if foot is None and (heel_mtp := _sides(motion, "heel", "mtp")) is not None:
        foot = heel_mtp / (FOOT_MTP_X - FOOT_HEEL_X)
    put("foot", foot)
    if foot is not None:
        spread = _foot_spread(motion)
        noisy = spread is not None and spread > RIGID_FOOT_MAX_SPREAD
        depths = _rest_depths(motion, height_band=not noisy)
        on_line = [] if noisy else [h for side in "lr" if (h := _line_distance(motion, side, "heel", "toe")) is not None]
        floor = max([*on_line, *depths.values()], default=0.0)
        ankle_height = max(ANKLE_HEIGHT_PER_FOOT * foot, floor)
        by_stature = None if noisy else _ankle_height_by_stature(motion, {**out, "ankle_height": ankle_height})
        if by_stature is not None and by_stature <= MAX_ANKLE_HEIGHT_PER_FOOT * foot:
            ankle_height = max(by_stature, floor)
        put("ankle_height", ankle_height)
        for name, depth in depths.items():
            put(f"{name}_height", max(ankle_height - depth, 0.0))
    return out


def _ankle_height_by_stature(motion: Motion, lengths: Mapping[str, float]) -> float | None:
    """The ankle height (m) that makes the body with ``lengths`` as tall as the file's
    subject: stature is sole to vertex standing upright, and in the reference pose the
    body stands upright on its soles, so the sole lies ``height_m`` below the head landmark.
    None when the file gives no height or no head, which the rule needs."""
    if "height_m" in motion.subject.defaulted or "head" not in motion.names:
        return None
    s = motion.subject
    skeleton = build_skeleton(BodyParams(s.height_m, s.mass_kg, s.sex, lengths=dict(lengths)))
    head = next(p for p in skeleton.landmarks if p.name == "head")
    stature = _upright_height(skeleton, head.segment, head.position) + skeleton.dimensions.geometry["ankle_height"] \
        - _upright_height(skeleton, "l_foot", np.zeros(3))
    return skeleton.dimensions.geometry["ankle_height"] + s.height_m - stature


def _upright_height(skeleton, segment: str, position: np.ndarray) -> float:
    """Height (m) of a point fixed in ``segment`` above the pelvis origin in the reference
    pose, where every joint is at identity and every frame is aligned with the pelvis's."""
    z = float(position[2])
    while segment is not None:
        part = skeleton.segment(segment)
        z += float(part.anchor[2])
        segment = part.parent
    return z


def _rest_depths(motion: Motion, height_band: bool = True) -> dict[str, float]:
    """Depth below the ankle along ``up`` (m) of the heel, toe and mtp while the foot rests
    flat on the ground, on the smoothed tracks (module docstring, "Noise"): frames among
    the slowest quarter of the ankle's, with the ankle within ``REST_HEIGHT_BAND`` of its
    lowest (only with ``height_band``) and the heel-toe line within ``REST_MAX_TILT`` of
    horizontal. Median over those frames, mean of both sides; a side
    with fewer than 3 such frames (a motion that never stands) says nothing."""
    up = np.asarray(motion.up, float) / np.linalg.norm(motion.up)
    half = _frames(motion, REST_SMOOTH_HALF_WINDOW_S)

    def track(name: str) -> np.ndarray:
        return centred_mean(joint_track(motion, name), half)

    out = {}
    for name in ("heel", "toe", "mtp"):
        values = []
        for side in "lr":
            ankle, point = track(f"{side}_ankle"), track(f"{side}_{name}")
            heel, toe = track(f"{side}_heel"), track(f"{side}_toe")
            speed = np.linalg.norm(np.gradient(ankle, axis=0), axis=1) * motion.fps
            height = ankle @ up
            finite = np.isfinite(speed) & np.all(np.isfinite(point), axis=1)
            if finite.sum() < 4:
                continue
            rest = finite & (speed <= np.percentile(speed[finite], REST_PERCENTILE))
            if height_band:
                rest &= height <= np.percentile(height[finite], 5.0) + REST_HEIGHT_BAND
            line = toe - heel
            with np.errstate(invalid="ignore"):
                tilt = np.abs(line @ up) / np.linalg.norm(line, axis=1)
            rest &= ~(tilt > math.sin(REST_MAX_TILT))  # NaN (no heel or toe): no test
            if rest.sum() >= 3:
                values.append(float(np.median((ankle[rest] - point[rest]) @ up)))
        if values:
            out[name] = float(np.mean(values))
    return out


def body_for(motion: Motion, lengths: Mapping[str, float] | None = None) -> Body3D:
    """The body of the motion's subject (mass, height, sex) with ``lengths`` (default: the
    file's :func:`estimate_lengths`)."""
    if lengths is None:
        lengths = estimate_lengths(motion)
    s = motion.subject
    return Body3D(BodyParams(s.height_m, s.mass_kg, s.sex, lengths=dict(lengths)))
