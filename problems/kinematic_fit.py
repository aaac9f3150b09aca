"""Kinematic fitting: a motion file's joint positions -> a pose sequence of the 12-part body.

``fit_motion(motion)`` finds the whole pose sequence ``q_{1:T}`` of
:class:`dynamics.body3d.Body3D` (35 coordinates per frame: root position, root and ball-joint
quaternions, hinge angles) whose landmarks best match the observed joint positions, in one
sparse NLP solved by IPOPT with exact first and second derivatives (:mod:`ocp.solve`)::

    E(q_{1:T}) = sum_t sum_j w_tj rho(|p_j(q_t) - y_tj|)                    data (robust)
               + 1/2 sum_t sum_k s_k (q_{t+1,k} - 2 q_{t,k} + q_{t-1,k})^2      smoothness
               + sum_t sum_quaternions a (|q|^2 - 1)^2                       norm gauge
               + 1/2 sum_t sum_k eps_k (q_{t,k} - qref_k)^2                  tiny prior

* **Data.** ``w_tj`` is the file's confidence (0 where a point is missing, so missing points
  and whole missing frames simply drop out). ``rho`` is the robust Student-t loss of the
  thesis (6.23), ``rho(r) = (n + 3)/2 log(1 + r^2 / (n sigma^2))`` with n = 150 and
  sigma = 5 mm: quadratic, ``r^2 / (2 sigma^2)``, for residuals below a few cm, logarithmic
  beyond ``sqrt(n) sigma`` = 6 cm, so an outlier's pull is bounded and decays like 1/r (a
  Cauchy loss of scale ``sqrt(n) sigma``; ``robust_scale`` changes that scale at the same
  quadratic part). It is not convex, so the fit runs in two IPOPT solves: first with a wide
  scale (``RELAXED_SCALE_M`` = 0.3 m, nearly least squares, which converges from the
  initial guess), then warm-started with the final scale.
* **Outlier gate.** The loss bounds an outlier's pull but does not remove it (at the default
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
* **Quaternions.** ``Body3D.landmarks`` renormalises its quaternions, so the data term does
  not depend on their norms; the penalty ``a (|q|^2 - 1)^2`` (the thesis' E_q, (6.21)) fixes
  that gauge direction, and the result is renormalised and made hemisphere-continuous
  over time (:func:`dynamics.quaternion.hemisphere_continuous`). The initial guess is
  hemisphere-continuous, and the smoothness term keeps it so during the solve.
* **Smoothness.** Second differences of every coordinate (raw quaternion components,
  metres, radians), weighted by ``s_k = (smoothness * fps)^4 h_k``, where ``h_k`` is the
  data term's stiffness for coordinate k when all the other coordinates adjust
  (``1 / [H^-1]_kk`` for the Gauss-Newton matrix H of all the file's landmarks at a
  generic pose, :func:`_stiffness`; a plain diagonal would over-smooth e.g. the pelvis
  rotation, which the hips and the lumbar joint can counter). For one coordinate this is a
  zero-phase low-pass of gain ``1 / (1 + 16 (smoothness fps)^4 sin^4(pi f / fps))``, about
  ``1 / (1 + (f / f_c)^4)`` with half power at ``f_c = 1 / (2 pi smoothness)``, so
  ``smoothness`` is a time constant in seconds that means the same at every frame rate.
  The default 0.01 s (f_c = 16 Hz) changes a 2 Hz component by 0.02 %, a 5 Hz one by 1 %:
  it does not visibly distort clean data (on the DeepMimic walk it changes the RMS error by
  < 0.1 mm; later stages differentiate q twice, so a stronger default would bias the
  inverse-dynamics forces), while it fills frames with too few observations by discrete
  cubic splines (the minimisers of summed squared second differences) and keeps
  directions the data do not fix (``SMOOTH_FLOOR``) continuous. ``smoothness=0`` turns it
  off. (Smoothing the landmark trajectories instead would make the filter exact for every
  coordinate at once, but its Hessian couples whole neighbouring frames and made each
  IPOPT iteration six times slower.)
* **Prior.** ``eps_k = 1e-8 x`` the mean stiffness, towards the reference pose (identity
  quaternions, zero hinges; not the root): negligible where data exist (< 0.001 mm on the
  synthetic tests), it keeps coordinates the file never observes (e.g. the arms of a file
  without elbows and wrists) at the reference pose instead of leaving the Hessian singular.
* **Bounds.** Elbow and knee flexion lie in ``HINGE_FLEX_BOUNDS`` (-20..170 degrees): an
  upper arm twisted by 180 degrees with the elbow bent backwards puts the wrist in the same
  place, and the bound removes that mirror solution (likewise the thigh and knee).
* **Initial guess** (:func:`initial_guess`), per frame from the data: root at the pelvis (or
  the hip midpoint), pelvis frame from the hip line (y) and the pelvis-lumbar direction (z,
  else the nominal up); thorax from the shoulder line and the lumbar-neck (or -head)
  direction; each upper arm / thigh from its proximal-distal direction, its twist from the
  plane of the elbow / knee (or, for a nearly straight leg, the heel-toe direction), the
  hinge angle from the angle between the segments; ankle flexion from the heel-toe
  direction; what a frame lacks is copied from the nearest frame that has it, and what
  no frame has stays at the reference pose. (The fit also converges from the reference
  joint angles with only the root from the data, in about twice the iterations.)

Why one whole-sequence NLP rather than warm-started frame-by-frame solves: missing points
and frames need no special handling (the smoothness term fills them from both sides, not
just from the past), and with exact Hessians the KKT matrix is block-banded (35 x 35 frame
blocks, coupled to two neighbours on each side only through the diagonal smoothness),
which MUMPS factorises in milliseconds: the 191-frame walk takes about 15 IPOPT iterations
and a few seconds.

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
                   ankle's distance from the heel-toe line. The file's foot points need not
                   be on the sole (shoe markers, the metatarsophalangeal joint centre)
heel_height,       heights of those landmarks above that sole at rest (>= 0); without them
toe_height,        the sole would follow points that sit above it and float above the
mtp_height         ground
=================  ==========================================================================

``hand`` and ``foot_width`` cannot be seen in joint centres and keep their de Leva /
default values, as does any key whose joints the file lacks. Conventions of the data that
differ from the body's stay as fit residuals (:attr:`PoseFit.joint_rms` reports them):
OpenSim's heel and toe are shoe markers 4-8 cm above the floor (the landmark heights
above absorb that), and its shoulders are
acromion markers 6 cm behind the lumbar-head line, which the rigid thorax cannot match
together with the head; DeepMimic's shoulders sit 2 cm above its neck joint (the body
needs them below: the thorax fit raises the neck instead), its ``mtp`` is at mid height of
the foot box rather than on the sole, and its ankle is a ball joint (the body's has 2 DOF).

``python -m problems.kinematic_fit FILE... [--frames N] [--smoothness S]`` fits each file
and prints the per-joint RMS errors.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Mapping, Sequence

import casadi as ca
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from dynamics.anthropometry import parse_sex, segment_parameters
from dynamics.body3d import Body3D, BodyParams
from dynamics.body3d.skeleton import FOOT_HEEL_X, FOOT_MTP_X, build_skeleton
from dynamics.quaternion import hemisphere_continuous
from ocp.layout import Layout
from ocp.solve import NLP, Solution, Solver, SolverOptions
from problems.cli import BAD_INPUT, Parser
from problems.motion import Motion, MotionError, read_motion

ANKLE_HEIGHT_PER_FOOT = 0.039 / 0.152
"""Ankle height over foot length, Drillis & Contini (both as fractions of body height)."""
MAX_ANKLE_HEIGHT_PER_FOOT = 0.6
"""An ankle height from the stature above this many foot lengths (a wrong height in the
file, a stooped chain of measured lengths) is not believed."""
REST_PERCENTILE = 25.0
REST_HEIGHT_BAND = 0.02  # m above the ankle's lowest height
REST_MAX_TILT = math.radians(20.0)
"""Frames whose ankle speed is in this lowest percentile count as the foot at rest."""
DEFAULT_SMOOTHNESS_S = 0.01
"""Smoothing time constant (s): half-power frequency 1 / (2 pi 0.01) = 16 Hz."""
STUDENT_DOF = 150.0
"""n of the Student-t data term (thesis (6.23))."""
STUDENT_SIGMA_M = 0.005
"""sigma_e of the Student-t data term (thesis (6.23)), m."""
RELAXED_SCALE_M = 0.3
"""Cauchy scale sqrt(n) sigma (m) of the first, nearly least-squares solve."""
HINGE_FLEX_BOUNDS = (math.radians(-20.0), math.radians(170.0))
"""Elbow and knee flexion range (rad): removes the twist-by-180-degrees mirror solution."""
PRIOR_FRACTION = 1e-8
"""Weight of the pull to the reference pose, relative to the mean data curvature."""
MIN_OBSERVED_FRACTION = 0.5
"""A frame is ``observed`` (fitted on its own) when at least this fraction of the file's
joints, and at least 3, have a positive weight."""
MIN_DROP_M = 0.001
"""Smallest shoulder drop below the neck (m); ``BodyParams`` needs a positive one."""
GATE_M = 0.05
"""Outlier gate (m): a rigid link may change its length by this much (plus 5 robust
standard deviations) before its points are suspected (:func:`inconsistent_points`)."""
SMOOTH_FLOOR = 1e-3
"""Smallest smoothness stiffness, relative to the mean: coordinates the data do not see
are still interpolated smoothly."""


# ---------------------------------------------------------------------------- lengths
def _point(motion: Motion, name: str) -> np.ndarray:
    """(T, 3) positions of a joint (NaN where missing or absent); ``pelvis`` falls back to
    the hip midpoint frame by frame."""
    p = motion.joint(name)
    if name == "pelvis":
        mid = 0.5 * (motion.joint("l_hip") + motion.joint("r_hip"))
        p = np.where(np.isnan(p), mid, p)
    return p


def _median(values: np.ndarray) -> float | None:
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else None


def _distance(motion: Motion, a: str, b: str) -> float | None:
    return _median(np.linalg.norm(_point(motion, a) - _point(motion, b), axis=1))


def _sides(motion: Motion, a: str, b: str) -> float | None:
    """Mean over the sides present of the median distance l_a-l_b and r_a-r_b."""
    found = [d for side in "lr" if (d := _distance(motion, f"{side}_{a}", f"{side}_{b}")) is not None]
    return float(np.mean(found)) if found else None


def _unit(v: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _line_distance(motion: Motion, side: str, a: str, b: str) -> float | None:
    """Median distance of the ankle from the line through joints a and b."""
    ankle, pa, pb = (_point(motion, f"{side}_{n}") for n in ("ankle", a, b))
    u = _unit(pb - pa)
    rel = ankle - pa
    perp = rel - np.sum(rel * u, axis=1, keepdims=True) * u
    return _median(np.linalg.norm(perp, axis=1))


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
    P = {n: _point(motion, n) for n in names}
    top = np.where(np.isnan(P["neck"]), P["head"], P["neck"])
    R = _frames(P["l_shoulder"] - P["r_shoulder"], top - P["lumbar"])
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
        depths = _rest_depths(motion)
        on_line = [h for side in "lr" if (h := _line_distance(motion, side, "heel", "toe")) is not None]
        floor = max([*on_line, *depths.values()], default=0.0)
        ankle_height = max(ANKLE_HEIGHT_PER_FOOT * foot, floor)
        by_stature = _ankle_height_by_stature(motion, {**out, "ankle_height": ankle_height})
        if by_stature is not None and by_stature <= MAX_ANKLE_HEIGHT_PER_FOOT * foot:
            ankle_height = max(by_stature, floor)
        put("ankle_height", ankle_height)
        for name, depth in depths.items():
            put(f"{name}_height", ankle_height - depth)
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


def _rest_depths(motion: Motion) -> dict[str, float]:
    """Depth below the ankle along ``up`` (m) of the heel, toe and mtp while the foot rests
    flat on the ground: frames among the slowest quarter of the ankle's, with the ankle
    within ``REST_HEIGHT_BAND`` of its lowest and the heel-toe line within
    ``REST_MAX_TILT`` of horizontal. Median over those frames, mean of both sides; a side
    with fewer than 3 such frames (a motion that never stands) says nothing."""
    up = np.asarray(motion.up, float) / np.linalg.norm(motion.up)
    out = {}
    for name in ("heel", "toe", "mtp"):
        values = []
        for side in "lr":
            ankle, point = _point(motion, f"{side}_ankle"), _point(motion, f"{side}_{name}")
            heel, toe = _point(motion, f"{side}_heel"), _point(motion, f"{side}_toe")
            speed = np.linalg.norm(np.gradient(ankle, axis=0), axis=1) * motion.fps
            height = ankle @ up
            finite = np.isfinite(speed) & np.all(np.isfinite(point), axis=1)
            if finite.sum() < 4:
                continue
            rest = finite & (speed <= np.percentile(speed[finite], REST_PERCENTILE))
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


# ---------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class PoseFit:
    """A fitted pose sequence.

    ``q`` (T, n_q): unit quaternions, hemisphere-continuous over time; ``observed`` (T,):
    the frame had enough observed joints to be fitted on its own (``MIN_OBSERVED_FRACTION``;
    other frames are filled by the smoothness term); ``joint_rms``: for each joint of the
    file, the RMS distance (m) between model landmark and data over the frames where it is
    observed and not rejected; ``rms``: the same over all those points (outliers that pass
    the gate included); ``lengths``: the lengths the body was built with; ``rejected``
    (T, J) bool: observations the outlier gate dropped (:func:`inconsistent_points`);
    ``solutions``: the IPOPT solves (relaxed, final).
    """

    body: Body3D
    t: np.ndarray
    q: np.ndarray
    observed: np.ndarray
    joint_rms: dict[str, float]
    rms: float
    lengths: dict[str, float]
    rejected: np.ndarray | None = None
    solutions: tuple[Solution, ...] = ()

    def landmarks(self) -> np.ndarray:
        """(T, 22, 3) model landmark positions (``body.landmark_names`` order)."""
        P = np.asarray(self.body.landmarks.map(len(self.t))(self.q.T))
        return P.reshape(3, -1, len(self.t), order="F").transpose(2, 1, 0)


# ---------------------------------------------------------------------------- initial guess
def _frames(y: np.ndarray, z_hint: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations with columns (x, y, z): y along ``y``, z the part of ``z_hint``
    orthogonal to it (NaN where undefined)."""
    y = _unit(y)
    z = _unit(z_hint - np.sum(z_hint * y, axis=-1, keepdims=True) * y)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)


def _limb(parent: np.ndarray, top: np.ndarray, mid: np.ndarray, end: np.ndarray,
          hint: np.ndarray, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """World rotation of a limb segment hanging from ``top`` to ``mid`` (its -z) whose hinge
    at ``mid`` bends the next segment (towards ``end``) to ``sign`` x for positive angles,
    and that hinge angle. ``hint`` (T, 3, world) sets the twist where the hinge is straight."""
    z = _unit(top - mid)
    d = _unit(end - mid)
    perp = d - np.sum(d * z, axis=1, keepdims=True) * z
    h = hint - np.sum(hint * z, axis=1, keepdims=True) * z
    h = np.where(np.isnan(h), parent[:, :, 0], h)  # no hint: the parent's x
    x = _unit(sign * perp + 0.1 * _unit(h))
    x = np.where(np.isnan(x), _unit(h), x)  # no distal point: the hint alone
    R = np.stack([x, np.cross(z, x), z], axis=-1)
    angle = np.arctan2(sign * np.sum(d * x, axis=1), -np.sum(d * z, axis=1))
    return R, angle


def _fill(values: np.ndarray, default: np.ndarray) -> np.ndarray:
    """Rows with NaN take the nearest row without; all-NaN gives ``default``."""
    ok = np.all(np.isfinite(values), axis=1)
    if not ok.any():
        return np.broadcast_to(default, values.shape).copy()
    good = np.flatnonzero(ok)
    idx = np.arange(len(values))
    nearest = good[np.clip(np.searchsorted(good, idx), 0, len(good) - 1)]
    left = good[np.clip(np.searchsorted(good, idx) - 1, 0, len(good) - 1)]
    nearest = np.where(np.abs(left - idx) <= np.abs(nearest - idx), left, nearest)
    return values[nearest]


def _relative_quaternion(R_parent: np.ndarray, R_child: np.ndarray) -> np.ndarray:
    R = np.einsum("tji,tjk->tik", R_parent, R_child)
    out = np.full((len(R), 4), np.nan)
    ok = np.all(np.isfinite(R), axis=(1, 2))
    if ok.any():
        xyzw = Rotation.from_matrix(R[ok]).as_quat()
        out[ok] = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    return out


def initial_guess(body: Body3D, motion: Motion) -> np.ndarray:
    """(T, n_q) starting poses from the data (module docstring), hemisphere-continuous."""
    c = body.coordinates
    T = motion.n_frames
    P = {n: _point(motion, n) for n in body.landmark_names}
    up = np.broadcast_to(motion.up, (T, 3))
    q = np.tile(body.reference_q(), (T, 1))

    root = _fill(P["pelvis"], q[0, 0:3])
    z_pelvis = np.where(np.isnan(P["lumbar"]), up, P["lumbar"] - root)
    R_pelvis = _frames(P["l_hip"] - P["r_hip"], z_pelvis)
    R_pelvis = _fill_rotation(R_pelvis)
    neck = np.where(np.isnan(P["neck"]), P["head"], P["neck"])
    neck = np.where(np.isnan(neck), 0.5 * (P["l_shoulder"] + P["r_shoulder"]), neck)
    z_thorax = np.where(np.isnan(neck - P["lumbar"]), R_pelvis[:, :, 2], neck - P["lumbar"])
    y_thorax = P["l_shoulder"] - P["r_shoulder"]
    y_thorax = np.where(np.isnan(y_thorax), R_pelvis[:, :, 1], y_thorax)
    R_thorax = _fill_rotation(_frames(y_thorax, z_thorax))
    quats = {"root": _relative_quaternion(np.broadcast_to(np.eye(3), (T, 3, 3)), R_pelvis),
             "lumbar": _relative_quaternion(R_pelvis, R_thorax)}
    angles: dict[str, np.ndarray] = {}
    for side in "lr":
        R_arm, elbow = _limb(R_thorax, P[f"{side}_shoulder"], P[f"{side}_elbow"], P[f"{side}_wrist"],
                             R_thorax[:, :, 0], +1.0)
        quats[f"{side}_shoulder"] = _relative_quaternion(R_thorax, R_arm)
        angles[f"{side}_elbow"] = elbow
        toe = np.where(np.isnan(P[f"{side}_toe"]), P[f"{side}_mtp"], P[f"{side}_toe"])
        heel = np.where(np.isnan(P[f"{side}_heel"]), P[f"{side}_ankle"], P[f"{side}_heel"])
        along = toe - heel
        R_thigh, knee = _limb(R_pelvis, P[f"{side}_hip"], P[f"{side}_knee"], P[f"{side}_ankle"],
                              along, -1.0)
        quats[f"{side}_hip"] = _relative_quaternion(R_pelvis, R_thigh)
        angles[f"{side}_knee"] = knee
        # shank = thigh after the knee (about +y); ankle flexion about -y: toes up is positive
        R_knee = Rotation.from_rotvec(np.outer(np.nan_to_num(knee), [0.0, 1.0, 0.0])).as_matrix()
        R_shank = np.einsum("tij,tjk->tik", R_thigh, R_knee)
        f = np.einsum("tji,tj->ti", R_shank, _unit(along))
        angles[f"{side}_ankle_flex"] = np.arctan2(f[:, 2], f[:, 0])
    lo, hi = HINGE_FLEX_BOUNDS
    for name, value in angles.items():
        sl = c.q_index(name)
        col = _fill(value[:, None], np.zeros(1))[:, 0]
        if name.endswith(("elbow", "knee")):
            col = np.clip(col, lo + 1e-3, hi - 1e-3)
        q[:, sl] = col[:, None]
    for name, value in quats.items():
        sl = c.q_index(name)
        q[:, sl] = hemisphere_continuous(_fill(value, np.array([1.0, 0, 0, 0])))
    q[:, 0:3] = root
    return q


def _fill_rotation(R: np.ndarray) -> np.ndarray:
    flat = _fill(R.reshape(len(R), 9), np.eye(3).ravel())
    return flat.reshape(-1, 3, 3)


# ---------------------------------------------------------------------------- outlier gate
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


def _without(motion: Motion, rejected: np.ndarray) -> Motion:
    """``motion`` with the ``rejected`` observations missing."""
    if not rejected.any():
        return motion
    positions = np.where(rejected[:, :, None], np.nan, motion.positions)
    return Motion(motion.fps, motion.up, motion.source, motion.names, positions,
                  np.where(rejected, 0.0, motion.confidence), motion.subject)


# ---------------------------------------------------------------------------- the NLP
GENERIC_FLEXION = 0.5
"""Elbow and knee angle (rad) of the pose at which the data term's stiffness is evaluated
(bent, so that the twist of the upper arms and thighs is seen)."""


def _stiffness(body: Body3D, columns: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """Curvature of the quadratic part of the data term per coordinate of ``q``, with unit
    weights on the landmarks ``columns``, at the reference pose with elbows and knees bent by
    ``GENERIC_FLEXION``: ``(diagonal, effective)``. ``diagonal`` is the Gauss-Newton diagonal
    (coordinate k moved alone); ``effective`` is 1 / [H^-1]_kk for the Gauss-Newton matrix H
    in the body's local chart (rotation vectors, the ``v`` of ``Body3D``), i.e. the stiffness
    of coordinate k when all the others adjust (e.g. the pelvis rotation is weak once the
    hips and the lumbar joint can counter-rotate). Quaternion blocks take 4 x (the mean of
    their three rotation-vector stiffnesses), since a rotation by dtheta changes a unit
    quaternion by |dtheta| / 2; unobservable directions get ~0."""
    c = body.coordinates
    q, v = ca.SX.sym("q", body.n_q), ca.SX.sym("v", body.n_v)
    P = ca.vec(body.landmarks(q)[:, list(columns)])
    jac = ca.Function("landmark_jacobians", [q, v], [ca.jacobian(P, q), ca.jacobian(body.qdot_from_v(q, v), v)])
    q0 = body.reference_q()
    for joint in ("l_elbow", "r_elbow", "l_knee", "r_knee"):
        q0[c.q_index(joint)] = GENERIC_FLEXION
    J_q, G = (np.asarray(m) for m in jac(q0, np.zeros(body.n_v)))
    k = (STUDENT_DOF + 3) / (STUDENT_DOF * STUDENT_SIGMA_M**2)
    diagonal = k * np.sum(J_q**2, axis=0)
    J_v = J_q @ G
    H = k * J_v.T @ J_v
    eps = 1e-9 * np.trace(H) / len(H)
    h_v = 1.0 / np.diag(np.linalg.inv(H + eps * np.eye(len(H))))
    effective = np.zeros(body.n_q)
    effective[0:3] = h_v[0:3]
    effective[3:7] = 4 * np.mean(h_v[3:6])
    for joint in c.ball_joints:
        effective[c.q_index(joint)] = 4 * np.mean(h_v[c.v_index(joint)])
    for joint in c.hinges:
        effective[c.q_index(joint)] = h_v[c.v_index(joint)]
    for o in body.quaternion_offsets:
        diagonal[o : o + 4] = np.mean(diagonal[o + 1 : o + 4])  # the scalar part has none at q0
    return diagonal, effective


@dataclass(frozen=True)
class FitProblem:
    """The whole-sequence NLP of :func:`build` and what its parameters mean: ``p`` = the
    observations (3 J x T, column-major by frame), the weights (J x T) and the Cauchy scale
    (m); ``columns`` are the body landmark indices of the file's joints."""

    nlp: NLP
    columns: tuple[int, ...]
    n_frames: int

    def parameters(self, y: np.ndarray, weights: np.ndarray, scale: float) -> np.ndarray:
        """``y`` (T, J, 3) with NaN allowed where ``weights`` (T, J) is 0."""
        y = np.where(weights[:, :, None] > 0, np.nan_to_num(y), 0.0)
        return np.concatenate([y.reshape(self.n_frames, -1).ravel(), weights.ravel(), [scale]])


def build(body: Body3D, names: Sequence[str], n_frames: int, fps: float,
          smoothness: float = DEFAULT_SMOOTHNESS_S) -> FitProblem:
    """The fitting NLP (module docstring) for ``n_frames`` frames of the joints ``names``."""
    if not (math.isfinite(smoothness) and smoothness >= 0):
        raise ValueError(f"smoothness must be a finite time in seconds >= 0, got {smoothness!r}")
    T, J, n_q = n_frames, len(names), body.n_q
    columns = tuple(body.landmark_names.index(n) for n in names)
    c = body.coordinates

    qs, ys, ws, scale = ca.SX.sym("q", n_q), ca.SX.sym("y", 3 * J), ca.SX.sym("w", J), ca.SX.sym("c")
    P = body.landmarks(qs)[:, list(columns)]
    r2 = ca.sum1((P - ca.reshape(ys, 3, J)) ** 2).T
    n, sigma2 = STUDENT_DOF, STUDENT_SIGMA_M**2
    # (n+3)/2 log(1 + r^2/(c^2)) scaled so that its quadratic part is r^2 / (2 sigma^2) * (n+3)/n
    # for every scale c (at c = sqrt(n) sigma it is exactly the thesis' (6.23))
    data = ca.dot(ws, (n + 3) / 2 * (scale**2 / (n * sigma2)) * ca.log1p(r2 / scale**2))
    h, h_eff = _stiffness(body, columns)
    h_mean = float(np.mean(h[h > 0]))
    gauge = 0
    for o in body.quaternion_offsets:
        gauge += max(h[o + 1], SMOOTH_FLOOR * h_mean) * (ca.sumsqr(qs[o : o + 4]) - 1) ** 2
    q_ref = body.reference_q()
    prior_w = np.full(n_q, PRIOR_FRACTION * h_mean)
    prior_w[0:7] = 0.0
    prior = 0.5 * ca.dot(ca.DM(prior_w), (qs - ca.DM(q_ref)) ** 2)
    frame = ca.Function("frame_cost", [qs, ys, ws, scale], [data + gauge + prior])

    layout = Layout()
    lower = np.full(n_q, -np.inf)
    upper = np.full(n_q, np.inf)
    for joint in ("l_elbow", "r_elbow", "l_knee", "r_knee"):
        lower[c.q_index(joint)], upper[c.q_index(joint)] = HINGE_FLEX_BOUNDS
    layout.add("q", (T, n_q), np.tile(lower, (T, 1)), np.tile(upper, (T, 1)))
    w, _ = layout.symbols()
    p = ca.MX.sym("p", 3 * J * T + J * T + 1)
    Q = ca.reshape(w, n_q, T)
    Y = ca.reshape(p[: 3 * J * T], 3 * J, T)
    W = ca.reshape(p[3 * J * T : 3 * J * T + J * T], J, T)
    f = ca.sum2(frame.map(T)(Q, Y, W, p[-1]))
    if T >= 3 and smoothness > 0:
        s = ca.DM((smoothness * fps) ** 4 * np.maximum(h_eff, SMOOTH_FLOOR * np.mean(h_eff)))
        D2 = Q[:, 2:] - 2 * Q[:, 1:-1] + Q[:, :-2]
        f = f + 0.5 * ca.dot(s, ca.sum2(D2**2))
    nlp = NLP(layout, w, p, f, ca.MX(0, 1), np.zeros(0), np.zeros(0), {})
    return FitProblem(nlp, columns, T)


# ---------------------------------------------------------------------------- fitting
def fit_motion(motion: Motion, lengths: Mapping[str, float] | None = None, *,
               smoothness: float = DEFAULT_SMOOTHNESS_S, robust_scale: float | None = None,
               gate: float | None = GATE_M, guess: np.ndarray | None = None,
               options: SolverOptions | None = None, progress: bool = False) -> PoseFit:
    """Fit the body to every frame of ``motion`` (module docstring).

    Args:
        lengths: body lengths (``BodyParams.lengths`` keys); default :func:`estimate_lengths`.
        smoothness: time constant (s) of the second-difference term; 0 turns it off.
        robust_scale: Cauchy scale (m) of the final solve; default ``sqrt(n) sigma`` of the
            thesis' Student-t (6.1 cm). ``math.inf`` gives plain weighted least squares.
        gate: outlier gate (m) of :func:`inconsistent_points`: observations that break the
            body's rigid links are dropped before the fit; None keeps every observation.
        guess: (T, n_q) starting poses (default :func:`initial_guess`), e.g. a previous fit.
        options: IPOPT settings (default: tol 1e-8, at most 200 iterations per solve).
        progress: print each solve's iterations, time and RMS to stderr.
    """
    start = time.perf_counter()
    lengths = estimate_lengths(motion) if lengths is None else dict(lengths)
    body = body_for(motion, lengths)
    scale = math.sqrt(STUDENT_DOF) * STUDENT_SIGMA_M if robust_scale is None else float(robust_scale)
    if not scale > 0:
        raise ValueError(f"robust_scale must be positive, got {robust_scale!r}")
    options = options or SolverOptions(tol=1e-8, constraint_tol=1e-8, max_iter=200)
    T = motion.n_frames
    rejected = (np.zeros((T, len(motion.names)), bool) if gate is None
                else inconsistent_points(motion, rigid_links(body), gate))
    motion = _without(motion, rejected)
    weights = np.where(motion.present, motion.confidence, 0.0)
    problem = build(body, motion.names, T, motion.fps, smoothness)
    solver = Solver(problem.nlp, options)
    if guess is None:
        guess = initial_guess(body, motion)
    elif np.shape(guess) != (T, body.n_q) or not np.all(np.isfinite(guess)):
        raise ValueError(f"guess must be a finite ({T}, {body.n_q}) array, got shape {np.shape(guess)}")
    if progress:
        print(f"kinematic fit: {T} frames x {body.n_q} unknowns, {int(rejected.sum())} observations "
              f"rejected by the gate, built in {time.perf_counter() - start:.1f} s", file=sys.stderr)
    solutions = []
    w = np.asarray(guess, float).ravel()
    stages = [min(RELAXED_SCALE_M, 1e6)] if scale < RELAXED_SCALE_M else []
    for c_stage in stages + [min(scale, 1e6)]:
        sol = solver.solve(w, problem.parameters(motion.positions, weights, c_stage))
        solutions.append(sol)
        w = sol.w
        if progress:
            rms = _residuals(body, problem.columns, w.reshape(T, body.n_q), motion.positions, weights)[1]
            print(f"  scale {c_stage:.3f} m: {sol.status}, {sol.iterations} iterations, "
                  f"{sol.wall_time:.1f} s, RMS {1000 * rms:.1f} mm", file=sys.stderr)
    q = body.normalize_q(w.reshape(T, body.n_q))
    for o in body.quaternion_offsets:
        q[:, o : o + 4] = hemisphere_continuous(q[:, o : o + 4])
    joint_rms, rms = _residuals(body, problem.columns, q, motion.positions, weights)
    counts = np.sum(weights > 0, axis=1)
    observed = (counts >= max(3, MIN_OBSERVED_FRACTION * len(motion.names)))
    if progress:
        print(f"  total {time.perf_counter() - start:.1f} s", file=sys.stderr)
    return PoseFit(body, motion.t, q, observed, dict(zip(motion.names, joint_rms)), rms,
                   dict(lengths), rejected, tuple(solutions))


def _residuals(body: Body3D, columns: Sequence[int], q: np.ndarray, y: np.ndarray,
               weights: np.ndarray) -> tuple[list[float], float]:
    T = len(q)
    P = np.asarray(body.landmarks.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    d2 = np.sum((P[:, list(columns)] - y) ** 2, axis=2)
    seen = weights > 0
    per_joint = [float(np.sqrt(np.mean(d2[seen[:, j], j]))) if seen[:, j].any() else math.nan
                 for j in range(len(columns))]
    return per_joint, float(np.sqrt(np.mean(d2[seen])))


# ---------------------------------------------------------------------------- CLI
def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.kinematic_fit",
                    description="Fit the 12-part body to motion files; print per-joint RMS errors.")
    parser.add_argument("files", nargs="+")
    parser.add_argument("--frames", type=int, default=None, help="fit only the first N frames")
    parser.add_argument("--smoothness", type=float, default=DEFAULT_SMOOTHNESS_S,
                        help="smoothing time constant in s (default %(default)s)")
    args = parser.parse_args(argv)
    for path in args.files:
        try:
            motion = read_motion(path)
            if args.frames is not None:
                motion = _first_frames(motion, args.frames)
            fit = fit_motion(motion, smoothness=args.smoothness, progress=True)
        except (MotionError, ValueError) as error:
            print(f"error: {error}", file=sys.stderr)
            return BAD_INPUT
        joints = ", ".join(f"{n} {1000 * v:.1f}" for n, v in fit.joint_rms.items())
        print(f"{path}: {len(fit.t)} frames, RMS {1000 * fit.rms:.1f} mm; per joint (mm): {joints}")
    return 0


def _first_frames(motion: Motion, n: int) -> Motion:
    if n < 1:
        raise ValueError(f"--frames must be >= 1, got {n}")
    return Motion(motion.fps, motion.up, motion.source, motion.names, motion.positions[:n],
                  motion.confidence[:n], motion.subject)


if __name__ == "__main__":
    raise SystemExit(main())
