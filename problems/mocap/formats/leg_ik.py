"""Joint centres by inverse kinematics of a scaled OpenSim Gait2354 model's legs.

OpenSim's IK tool poses the scaled model so that its markers best match the measured ones
(weighted least squares over the markers, frame by frame); its joint centres are then the
joints' child-frame origins. This module does the same for the model's lower limbs, with
the model's own kinematics:

* pelvis: free (6 DOF);
* hip: ball joint at the pelvis's hip offset (femur origin);
* knee: 1 DOF, flexion about the femur's z axis, the tibia origin translated in the femur
  frame by the model's flexion-coupled splines (x(q), y(q)) times the femur scale factor
  (Yamaguchi and Zajac 1989, as Gait2354 defines it; here natural cubic splines through the
  model's knots, where OpenSim evaluates its SimmSpline through the same knots, so the two
  may differ slightly between knots); knee centre = tibia origin;
* ankle: revolute about the model's ankle axis at the tibia's ankle offset (talus origin =
  ankle centre); subtalar: revolute about its axis at the talus's subtalar offset (calcn);
* mtp centre: the calcn's mtp offset (toes origin; the model's toe markers are on calcn).

Markers (:data:`MARKERS`, m, in their body frames) are the model's pelvis, thigh, shank and
foot markers, all weighted alike (the example's IK weights are not distributed with it), and
the subtalar angles free, where the example's own IK kept them constant (5.17 deg right,
14.95 deg left, in its subject01_walk1_ik.mot). The
trunk and its markers are left out: with the lumbar joint's 3 rotations free they reach the
pelvis only through the position of that joint.

A model's numbers are a :class:`LegModel`; the default, :data:`SUBJECT01`, holds those of
``Pipelines/Gait2354_Simbody/OutputReference/subject01_simbody.osim``
(opensim-org/opensim-models, CC BY 3.0; Delp et al. 1990, Anderson and Pandy 1999): the
generic Gait2354 scaled to the example's static trial by OpenSim's Scale tool, its markers
placed on that trial. They belong to that subject. Coordinates are OpenSim's (x anterior,
y up, z right in the model's default pose); the fit works in any right-handed world axes.

(:mod:`~problems.mocap.formats.scaling` makes a LegModel for another subject from the
generic model and a static trial, and uses :func:`fit` with per-marker weights.)

Every frame is its own least-squares problem, solved for all frames at once by
Levenberg-Marquardt (forward-difference Jacobian, a damping per frame, steps kept only where
they lower that frame's sum of squares) from rigid fits of each segment's markers, until
no frame's proposed step moves a coordinate by more than :data:`STEP_TOLERANCE` (or
:data:`MAX_ITERATIONS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from problems.mocap.formats.joint_centres import rigid_fit

MARKERS: Mapping[str, Mapping[str, tuple[float, float, float]]] = {
    "pelvis": {"R.ASIS": (0.0228989, 0.0358624, 0.130116), "L.ASIS": (0.0291329, 0.0276591, -0.131894),
               "V.Sacral": (-0.172091, 0.0400029, 0.00619843)},
    "femur_r": {"R.Thigh.Upper": (0.0507116, -0.220081, 0.0883855), "R.Thigh.Front": (0.107902, -0.281747, -0.00690114),
                "R.Thigh.Rear": (0.0395109, -0.340915, 0.0789543)},
    "femur_l": {"L.Thigh.Upper": (0.0358442, -0.20749, -0.0932573), "L.Thigh.Front": (0.114084, -0.249177, -0.0175704),
                "L.Thigh.Rear": (0.025891, -0.316213, -0.0778532)},
    "tibia_r": {"R.Shank.Upper": (-0.0233139, -0.0603613, 0.070733), "R.Shank.Front": (0.0516752, -0.0954298, 0.0163046),
                "R.Shank.Rear": (-0.00738164, -0.145526, 0.0800029)},
    "tibia_l": {"L.Shank.Upper": (0.00398588, -0.071611, -0.0777086), "L.Shank.Front": (0.0481427, -0.121536, -0.0223037),
                "L.Shank.Rear": (-0.0132436, -0.114739, -0.0885072)},
    "calcn_r": {"R.Heel": (-0.0204819, 0.0172884, -0.00503735), "R.Midfoot.Sup": (0.122708, 0.0309658, -0.0403332),
                "R.Midfoot.Lat": (0.117766, 0.011129, 0.0669726), "R.Toe.Lat": (0.207693, -0.0114107, 0.0760669),
                "R.Toe.Med": (0.209814, 0.00169807, -0.0323684), "R.Toe.Tip": (0.270734, 0.00315005, -0.000612297)},
    "calcn_l": {"L.Heel": (-0.0226192, 0.0268643, 0.00786188), "L.Midfoot.Sup": (0.149706, 0.0307045, 0.0342606),
                "L.Midfoot.Lat": (0.131321, 0.0305726, -0.064363), "L.Toe.Lat": (0.194745, 0.00778416, -0.0748386),
                "L.Toe.Med": (0.211787, 0.00788619, 0.0273165), "L.Toe.Tip": (0.260978, 0.00906907, 0.00201318)},
}
"""Model marker coordinates (m) in their bodies' frames."""

HIP = {"r": (-0.0724376, -0.0677245, 0.0855522), "l": (-0.0724376, -0.0677245, -0.0855522)}
"""Hip centres in the pelvis frame (the hip joints' parent offsets), m."""
FEMUR_SCALE = 1.14724
"""The knee splines' multiplier (the femur's scale factor)."""
KNEE_X = ((-2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178,
           1.52146, 2.0944),
          (-0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435,
           -0.00525))
"""Knee translation along the femur's x (m, unscaled) at knee angles (rad; flexion < 0)."""
KNEE_Y = ((-2.0944, -1.22173, -0.523599, -0.349066, -0.174533, 0.159149, 2.0944),
          (-0.4226, -0.4082, -0.399, -0.3976, -0.3966, -0.395264, -0.396))
"""Knee translation along the femur's y (m, unscaled)."""
ANKLE = (0.0, -0.425065, 0.0)
"""Ankle centre (talus origin) in the tibia frame, m."""
ANKLE_AXIS = {"r": (-0.10501355, -0.17402245, 0.97912632), "l": (0.10501355, 0.17402245, 0.97912632)}
SUBTALAR = {"r": (-0.0543287, -0.0467314, 0.00882271), "l": (-0.0543287, -0.0467314, -0.00882271)}
"""Calcn origin in the talus frame, m."""
SUBTALAR_AXIS = {"r": (0.78717961, 0.60474746, -0.12094949), "l": (-0.78717961, -0.60474746, -0.12094949)}
MTP = {"r": (0.183643, -0.00205417, 0.00110925), "l": (0.183643, -0.00205417, -0.00110925)}
"""Mtp centre (toes origin) in the calcn frame, m."""



@dataclass(frozen=True)
class LegModel:
    """The numbers of one scaled Gait2354 leg model (m, body frames; see the module
    docstring): marker coordinates {body: {label: xyz}}, hip centres in the pelvis {"r",
    "l": xyz}, the knee splines' multiplier, the ankle centre in the tibia, the calcn origin
    in the talus and the mtp centre in the calcn ({"r", "l": xyz} each, ankle one xyz). The
    joint axes and the knee splines' knots are the model's own and do not scale."""
    markers: Mapping[str, Mapping[str, tuple[float, float, float]]]
    hip: Mapping[str, tuple[float, float, float]]
    femur_scale: float
    ankle: tuple[float, float, float]
    subtalar: Mapping[str, tuple[float, float, float]]
    mtp: Mapping[str, tuple[float, float, float]]


SUBJECT01 = LegModel(MARKERS, HIP, FEMUR_SCALE, ANKLE, SUBTALAR, MTP)
"""The example's scaled model, subject01_simbody.osim (the default)."""

JOINTS = ("r_hip", "l_hip", "r_knee", "l_knee", "r_ankle", "l_ankle", "r_mtp", "l_mtp")
"""The joint centres :func:`joint_centres` returns."""
N_Q = 18  # pelvis rotation vector, translation; per leg: hip rotation vector, knee, ankle, subtalar
STEP_TOLERANCE = 1e-8
"""Convergence: the largest coordinate step (rad or m) of the last iteration."""
MAX_ITERATIONS = 100

_KX, _KY = CubicSpline(*KNEE_X, bc_type="natural"), CubicSpline(*KNEE_Y, bc_type="natural")


def _axis_rotation(axis: tuple[float, float, float], angle: np.ndarray) -> np.ndarray:
    a = np.asarray(axis) / np.linalg.norm(axis)
    return Rotation.from_rotvec(angle[:, None] * a).as_matrix()


def _apply(R: np.ndarray, p, t: np.ndarray) -> np.ndarray:
    """R (T, 3, 3) p (3,) or (n, 3) + t (T, 3) -> (T, 3) or (T, n, 3)."""
    p = np.asarray(p, float)
    if p.ndim == 1:
        return np.einsum("tij,j->ti", R, p) + t
    return np.einsum("tij,nj->tni", R, p) + t[:, None]


def pose(q: np.ndarray, model: LegModel = SUBJECT01) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Model markers {body: (T, n, 3)} and joint centres {joint: (T, 3)} at the coordinates
    q (T, :data:`N_Q`), in the frame the pelvis pose is given in."""
    Rp = Rotation.from_rotvec(q[:, 0:3]).as_matrix()
    tp = q[:, 3:6]
    M = model.markers
    markers = {"pelvis": _apply(Rp, list(M["pelvis"].values()), tp)}
    joints = {}
    for i, s in enumerate("rl"):
        o = 6 + 6 * i
        Rf = Rp @ Rotation.from_rotvec(q[:, o:o + 3]).as_matrix()
        hip = _apply(Rp, model.hip[s], tp)
        knee_angle = q[:, o + 3]
        shift = model.femur_scale * np.stack([_KX(knee_angle), _KY(knee_angle), np.zeros_like(knee_angle)], axis=1)
        knee = hip + np.einsum("tij,tj->ti", Rf, shift)
        Rt = Rf @ _axis_rotation((0.0, 0.0, 1.0), knee_angle)
        ankle = _apply(Rt, model.ankle, knee)
        Rtalus = Rt @ _axis_rotation(ANKLE_AXIS[s], q[:, o + 4])
        calcn = _apply(Rtalus, model.subtalar[s], ankle)
        Rc = Rtalus @ _axis_rotation(SUBTALAR_AXIS[s], q[:, o + 5])
        frames = {f"femur_{s}": (Rf, hip), f"tibia_{s}": (Rt, knee), f"calcn_{s}": (Rc, calcn)}
        for body, (R, origin) in frames.items():
            markers[body] = _apply(R, list(M[body].values()), origin)
        joints.update({f"{s}_hip": hip, f"{s}_knee": knee, f"{s}_ankle": ankle, f"{s}_mtp": _apply(Rc, model.mtp[s], calcn)})
    return markers, joints


def segment_frames(q: np.ndarray, model: LegModel = SUBJECT01) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Each marker-carrying body's pose {body: (R (T, 3, 3), origin (T, 3))} at q: the frame
    its marker coordinates are in (used to place markers on a model)."""
    Rp = Rotation.from_rotvec(q[:, 0:3]).as_matrix()
    out = {"pelvis": (Rp, q[:, 3:6])}
    _, joints = pose(q, model)
    for i, s in enumerate("rl"):
        o = 6 + 6 * i
        Rf = Rp @ Rotation.from_rotvec(q[:, o:o + 3]).as_matrix()
        Rt = Rf @ _axis_rotation((0.0, 0.0, 1.0), q[:, o + 3])
        Rtalus = Rt @ _axis_rotation(ANKLE_AXIS[s], q[:, o + 4])
        Rc = Rtalus @ _axis_rotation(SUBTALAR_AXIS[s], q[:, o + 5])
        calcn = _apply(Rtalus, model.subtalar[s], joints[f"{s}_ankle"])
        out.update({f"femur_{s}": (Rf, joints[f"{s}_hip"]), f"tibia_{s}": (Rt, joints[f"{s}_knee"]),
                    f"calcn_{s}": (Rc, calcn)})
    return out


def _start(measured: Mapping[str, np.ndarray], model: LegModel) -> np.ndarray:
    """Coordinates (T, N_Q) from each segment's rigid fit: pelvis pose, hip rotation, the
    knee's flexion from the thigh and shank fits; ankle and subtalar 0."""
    T = len(measured["pelvis"])
    q = np.zeros((T, N_Q))
    local = {b: np.array(list(m.values())) for b, m in model.markers.items()}
    for k in range(T):
        Rp, tp = rigid_fit(local["pelvis"], measured["pelvis"][k])
        q[k, 0:3], q[k, 3:6] = Rotation.from_matrix(Rp).as_rotvec(), tp
        for i, s in enumerate("rl"):
            Rf, _ = rigid_fit(local[f"femur_{s}"], measured[f"femur_{s}"][k])
            Rt, _ = rigid_fit(local[f"tibia_{s}"], measured[f"tibia_{s}"][k])
            relative = Rf.T @ Rt
            q[k, 6 + 6 * i:9 + 6 * i] = Rotation.from_matrix(Rp.T @ Rf).as_rotvec()
            q[k, 9 + 6 * i] = np.arctan2(relative[1, 0], relative[0, 0])
    return q


def fit(measured: Mapping[str, np.ndarray], model: LegModel = SUBJECT01,
        weights: Mapping[str, np.ndarray] | None = None, subtalar_weight: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates q (T, :data:`N_Q`) minimising, frame by frame, sum_i w_i |model marker i -
    measured marker i|^2 (+ ``subtalar_weight`` q_subtalar^2 per side, as OpenSim's
    coordinate tasks), and the weighted residuals (T, m). ``measured`` {body: (T, n, 3)}
    holds every frame's markers in the order of ``model.markers[body]`` (all finite);
    ``weights`` {body: (n,)} default 1."""
    target = np.concatenate([measured[b] for b in model.markers], axis=1)  # (T, M, 3)
    w = np.ones(target.shape[1]) if weights is None else np.concatenate([weights[b] for b in model.markers])
    root_w = np.sqrt(w)[None, :, None]
    subtalar = [6 + 5, 12 + 5]

    def residual(q: np.ndarray) -> np.ndarray:
        markers, _ = pose(q, model)
        r = (root_w * (np.concatenate([markers[b] for b in model.markers], axis=1) - target)).reshape(len(q), -1)
        return np.concatenate([r, np.sqrt(subtalar_weight) * q[:, subtalar]], axis=1) if subtalar_weight else r

    q = _levenberg_marquardt(residual, _start(measured, model))
    return q, residual(q)


def joint_centres(marker: Callable[[str], np.ndarray], model: LegModel = SUBJECT01) -> tuple[dict[str, np.ndarray], float]:
    """Joint centres {joint: (T, 3)} (:data:`JOINTS`) by IK of the model, and the fit's
    marker RMS (m). ``marker(label)`` gives a measured trajectory (T, 3), m. Frames where
    a marker is missing give NaN."""
    measured = {b: np.stack([marker(n) for n in m], axis=1) for b, m in model.markers.items()}
    T = len(measured["pelvis"])
    complete = np.all([np.all(np.isfinite(p), axis=(1, 2)) for p in measured.values()], axis=0)
    out = {j: np.full((T, 3), np.nan) for j in JOINTS}
    if not complete.any():
        return out, float("nan")
    q, r = fit({b: p[complete] for b, p in measured.items()}, model)
    _, joints = pose(q, model)
    for j in JOINTS:
        out[j][complete] = joints[j]
    return out, float(np.sqrt(np.mean(np.sum(r.reshape(-1, 3) ** 2, axis=1))))


def _levenberg_marquardt(residual: Callable[[np.ndarray], np.ndarray], q: np.ndarray) -> np.ndarray:
    """Minimise |residual(q)[k]|^2 for every frame k (rows of q), see the module docstring."""
    q = q.copy()
    r = residual(q)
    damping = np.full(len(q), 1e-3)
    h = 1e-7
    for _ in range(MAX_ITERATIONS):
        J = np.empty(r.shape + (N_Q,))
        for i in range(N_Q):  # forward differences: the Jacobian only steers the steps
            up = q.copy()
            up[:, i] += h
            J[:, :, i] = (residual(up) - r) / h
        JTJ = np.einsum("kmi,kmj->kij", J, J)
        g = np.einsum("kmi,km->ki", J, r)
        A = JTJ + damping[:, None, None] * (np.eye(N_Q) * np.diagonal(JTJ, axis1=1, axis2=2)[:, :, None] + 1e-12 * np.eye(N_Q))
        step = -np.linalg.solve(A, g[:, :, None])[:, :, 0]
        trial = residual(q + step)
        better = np.sum(trial ** 2, axis=1) <= np.sum(r ** 2, axis=1)
        q[better] += step[better]
        r[better] = trial[better]
        damping = np.where(better, damping / 3, damping * 4)
        if np.max(np.abs(step)) < STEP_TOLERANCE:  # every frame's proposed step, taken or not
            break
    return q
