"""Forward differences of pose sequences, quaternion-aware (thesis §2.3.2, §5.3.2, ch. 6).

A pose vector ``q`` mixes plain coordinates (positions, hinge angles) and unit quaternions
(w, x, y, z), described by a :class:`PoseLayout`. Its velocity vector ``v`` walks ``q`` in
order, keeping every plain coordinate and replacing every quaternion by the 3-component
angular velocity in the frame the quaternion maps from (body frame: thesis omega', (2.58));
this is the ``q``/``v`` pair of :class:`dynamics.body3d.Body3D`
(``PoseLayout.of(body)``).

Indexing (frames t = 0 .. T-1 sampled every ``dt`` seconds). The differences are those
that explicit Euler reproduces exactly (thesis §5.3.2):

    q_{t+1} = q_t (+) dt v_t       (plain: q_t + dt v_t; quaternion: normalise(q_t + dt/2 q_t o (0, w_t)))
    v_{t+1} = v_t + dt vdot_t

so ``v[t]`` (t = 0 .. T-2) is computed from frames t and t+1 and belongs to frame t, and
``vdot[t] = (v[t+1] - v[t]) / dt`` (t = 0 .. T-3) from frames t, t+1, t+2 also belongs
to frame t. Inverse dynamics at frame t uses ``(q[t], v[t], vdot[t])``, t = 0 .. T-3.

Quaternions: ``qdot_t = (alpha q_{t+1} - q_t) / dt`` with ``alpha`` such that
``qdot_t . q_t = 0`` (:func:`dynamics.quaternion.finite_difference`), then
``w_t = vec(2 q_t* o qdot_t)`` (:func:`dynamics.quaternion.body_angular_velocity`); that is
``w_t = 2 vec(r) / (dt r_w)`` with ``r = q_t* o q_{t+1}``, the exact inverse of the Euler
step above. Changing the sign of any ``q_t`` leaves every ``w`` unchanged, so sequences
need no hemisphere alignment (and a symbolic sequence inside an NLP cannot be flipped);
consecutive quaternions must not be 180 degrees of rotation apart (``r_w = 0``).
Quaternions are normalised before differencing unless ``normalize=False`` (decision
variables in an NLP drift off the unit sphere).

Backends: numpy arrays ``(T, n_q)`` give ``(T-1, n_v)`` numpy arrays; casadi matrices (SX,
MX, DM) ``n_q x T`` (frames as columns, the casadi habit) give ``n_v x (T-1)`` of the same
type, built by mapping one SX Function over the frames. Both evaluate the same formulas.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Union

import casadi as ca
import numpy as np

from dynamics import quaternion as qn

Frames = Union[np.ndarray, ca.SX, ca.MX, ca.DM]
_CASADI = (ca.SX, ca.MX, ca.DM)


class _HasPoseLayout(Protocol):
    n_q: int
    quaternion_offsets: tuple[int, ...]


@dataclass(frozen=True)
class PoseLayout:
    """Which entries of a pose vector of length ``n_q`` are quaternions: each offset starts
    a block of 4 (w, x, y, z); the rest are plain coordinates."""

    n_q: int
    quaternion_offsets: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if not (isinstance(self.n_q, int) and self.n_q > 0):
            raise ValueError(f"n_q must be a positive integer, got {self.n_q!r}")
        offsets = tuple(sorted(int(o) for o in self.quaternion_offsets))
        for a, b in zip(offsets, offsets[1:]):
            if b < a + 4:
                raise ValueError(f"quaternion blocks at {a} and {b} overlap")
        if offsets and (offsets[0] < 0 or offsets[-1] + 4 > self.n_q):
            raise ValueError(f"quaternion offsets {offsets} do not fit in n_q = {self.n_q}")
        object.__setattr__(self, "quaternion_offsets", offsets)

    @classmethod
    def of(cls, model: _HasPoseLayout) -> PoseLayout:
        """The layout of a model with ``n_q`` and ``quaternion_offsets`` (e.g. Body3D)."""
        return cls(model.n_q, tuple(model.quaternion_offsets))

    @property
    def n_v(self) -> int:
        return self.n_q - len(self.quaternion_offsets)

    def blocks(self) -> list[tuple[str, int, int, int]]:
        """``(kind, q_start, v_start, q_size)`` runs, kind "plain" or "quaternion"."""
        out, qi, vi = [], 0, 0
        for o in self.quaternion_offsets:
            if o > qi:
                out.append(("plain", qi, vi, o - qi))
                vi += o - qi
            out.append(("quaternion", o, vi, 4))
            qi, vi = o + 4, vi + 3
        if qi < self.n_q:
            out.append(("plain", qi, vi, self.n_q - qi))
        return out


def _check_dt(dt: float) -> float:
    if isinstance(dt, _CASADI):
        return dt
    if not (isinstance(dt, (int, float, np.floating)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive finite number of seconds, got {dt!r}")
    return float(dt)


# ------------------------------------------------------------------ one step (both backends)
def _normalise(q, be_numpy: bool):
    return q / np.linalg.norm(q, axis=-1, keepdims=True) if be_numpy else qn.normalize(q)


def _velocity(layout: PoseLayout, q0, q1, dt, normalize: bool, numpy: bool):
    """v from two frames: numpy rows ``(..., n_q)`` or casadi columns ``n_q x 1``."""
    parts = []
    for kind, qs, _, size in layout.blocks():
        if numpy:
            a, b = q0[..., qs : qs + size], q1[..., qs : qs + size]
        else:
            a, b = q0[qs : qs + size], q1[qs : qs + size]
        if kind == "plain":
            parts.append((b - a) / dt)
            continue
        if normalize:
            a, b = _normalise(a, numpy), _normalise(b, numpy)
        qdot = qn.finite_difference(a, b, dt)
        parts.append(qn.body_angular_velocity(a, qdot))
    return np.concatenate(parts, axis=-1) if numpy else ca.vertcat(*parts)


def velocity_function(layout: PoseLayout, normalize: bool = True) -> ca.Function:
    """SX Function ``forward_velocity(q, q_next, dt) -> v`` for one pair of frames."""
    q0, q1, dt = ca.SX.sym("q", layout.n_q), ca.SX.sym("q_next", layout.n_q), ca.SX.sym("dt")
    v = _velocity(layout, q0, q1, dt, normalize, numpy=False)
    return ca.Function("forward_velocity", [q0, q1, dt], [v], ["q", "q_next", "dt"], ["v"])


def _frames(qs: Frames, n: int, what: str):
    if isinstance(qs, _CASADI):
        if qs.shape[0] != n or qs.shape[1] < 2:
            raise ValueError(f"expected {what} of shape ({n}, T >= 2) (frames as columns), got {qs.shape}")
        return qs
    arr = np.asarray(qs, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != n or arr.shape[0] < 2:
        raise ValueError(f"expected {what} of shape (T >= 2, {n}), got {arr.shape}")
    return arr


def velocities(qs: Frames, dt: float, layout: PoseLayout, normalize: bool = True) -> Frames:
    """``v[t]`` from frames t and t+1, t = 0 .. T-2 (module docstring for shapes)."""
    dt = _check_dt(dt)
    qs = _frames(qs, layout.n_q, "poses")
    if isinstance(qs, _CASADI):
        steps = qs.shape[1] - 1
        return velocity_function(layout, normalize).map(steps)(qs[:, :-1], qs[:, 1:], dt)
    return _velocity(layout, qs[:-1], qs[1:], dt, normalize, numpy=True)


def accelerations(vs: Frames, dt: float) -> Frames:
    """``vdot[t] = (v[t+1] - v[t]) / dt``, t = 0 .. len(v) - 2 (rows for numpy, columns for casadi)."""
    dt = _check_dt(dt)
    if isinstance(vs, _CASADI):
        if vs.shape[1] < 2:
            raise ValueError(f"need at least 2 velocity columns, got shape {vs.shape}")
        return (vs[:, 1:] - vs[:, :-1]) / dt
    arr = np.asarray(vs, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 2:
        raise ValueError(f"need a (T >= 2, n_v) velocity array, got shape {arr.shape}")
    return (arr[1:] - arr[:-1]) / dt


def forward_differences(
    qs: Frames, dt: float, layout: PoseLayout, normalize: bool = True
) -> tuple[Frames, Frames]:
    """``(v, vdot)`` of a pose sequence: ``v`` has T-1 frames, ``vdot`` T-2; index t of
    both belongs to frame t (module docstring). Needs T >= 3."""
    v = velocities(qs, dt, layout, normalize)
    return v, accelerations(v, dt)


def euler_step(q: Frames, v: Frames, dt: float, layout: PoseLayout) -> Frames:
    """The explicit Euler step the differences invert: plain ``q + dt v``; quaternion
    ``normalise(q + dt/2 q o (0, w))``. numpy ``(..., n_q)``/``(..., n_v)`` or casadi columns."""
    dt = _check_dt(dt)
    numpy = not isinstance(q, _CASADI) and not isinstance(v, _CASADI)
    if numpy:
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    parts = []
    for kind, qs, vs, size in layout.blocks():
        a = q[..., qs : qs + size] if numpy else q[qs : qs + size]
        if kind == "plain":
            parts.append(a + dt * (v[..., vs : vs + size] if numpy else v[vs : vs + size]))
            continue
        w = v[..., vs : vs + 3] if numpy else v[vs : vs + 3]
        a = _normalise(a, numpy)
        parts.append(_normalise(a + dt * qn.qdot_from_body_angular_velocity(a, w), numpy))
    return np.concatenate(parts, axis=-1) if numpy else ca.vertcat(*parts)


ALIGNMENTS = ("centred", "euler")
"""How forward differences are paired with the poses a model is evaluated at
(:func:`aligned`)."""


@dataclass(frozen=True)
class Aligned:
    """Poses, velocities and accelerations at the frames a model is evaluated at:
    ``frames`` (T-2,) their indices in the input; ``q`` (T-2, n_q), ``v``, ``vdot`` (T-2, n_v)."""

    frames: np.ndarray
    q: np.ndarray
    v: np.ndarray
    vdot: np.ndarray


def aligned(qs: np.ndarray, dt: float, layout: PoseLayout, alignment: str = "centred") -> Aligned:
    """Forward differences of a numpy pose sequence (T >= 3, n_q), paired with the poses.

    ``vdot[t]`` is a centred second difference about frame t+1, so "centred" (the default)
    evaluates the model at frame t+1: ``q[t+1]``, ``v = (v[t] + v[t+1]) / 2``, ``vdot[t]``,
    which is second order on sampled continuous motion. "euler" is the thesis' pairing
    (5.3.2) ``(q[t], v[t], vdot[t])``, which explicit Euler inverts exactly but which lags the
    acceleration by one frame on sampled motion (an O(dt) bias, e.g. in contact damping)."""
    if alignment not in ALIGNMENTS:
        raise ValueError(f"alignment must be one of {ALIGNMENTS}, got {alignment!r}")
    q = np.asarray(qs, dtype=float)
    if q.ndim != 2 or q.shape[1] != layout.n_q or len(q) < 3:
        raise ValueError(f"a pose sequence is (T >= 3, {layout.n_q}), got {q.shape}")
    v, vdot = forward_differences(q, dt, layout)
    frames = np.arange(len(q) - 2)
    if alignment == "centred":
        return Aligned(frames + 1, q[1:-1], 0.5 * (v[:-1] + v[1:]), vdot)
    return Aligned(frames, q[:-2], v[:-1], vdot)
