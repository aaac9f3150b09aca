"""From a pose sequence of the 12-part body to contact data, and from an estimate to forces.

Frames and differences. ``ocp.differences`` gives forward differences v[t] (frames t,
t+1) and vdot[t] = (v[t+1] - v[t]) / dt, which explicit Euler inverts exactly. vdot[t] is
a centred second difference about frame t+1, so the model is evaluated there ("centred"
pairing, the default): q[t+1], v = (v[t] + v[t+1]) / 2, vdot[t]. The thesis pairs vdot[t]
with (q[t], v[t]) ("euler"); on sampled continuous motion that lags the acceleration by
one frame and biases the damping by O(dt) (measured with the bouncing ball,
``problems.bouncing_ball``: +85 % in dN at 200 Hz), while the centred pairing is second
order. Either way the output frames are the ones the model is evaluated at.

Root wrench. ``Body3D.inverse_dynamics`` is linear in the contact forces, so per frame it
is evaluated once without contact (``root0``) and differentiated once by the stacked
contact forces (``maps``); ``problems.contact_fit`` then only evaluates the contact law.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics.body3d import Body3D
from dynamics.contact import ContactLaw
from ocp.differences import PoseLayout, forward_differences
from problems.contact_data import ContactData, Environment, theta_from_environment
from problems.contact_fit import contact_forces

ALIGNMENTS = ("centred", "euler")
STANDARD_GRAVITY = 9.81  # m/s^2


@dataclass(frozen=True)
class Kinematics:
    """The pose sequence at the frames the model is evaluated at: q (T', n_q), v, vdot
    (T', n_v) in ``Body3D``'s coordinates; ``frames`` their indices in the input."""

    frames: np.ndarray
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    vdot: np.ndarray


def kinematics(body: Body3D, q: np.ndarray, fps: float, alignment: str = "centred") -> Kinematics:
    """Velocities and accelerations of a pose sequence q (T, n_q) sampled at ``fps``."""
    if alignment not in ALIGNMENTS:
        raise ValueError(f"alignment must be one of {ALIGNMENTS}, got {alignment!r}")
    q = np.asarray(q, float)
    if q.ndim != 2 or q.shape[1] != body.n_q or len(q) < 3:
        raise ValueError(f"a pose sequence is (T >= 3, {body.n_q}), got {q.shape}")
    dt = 1.0 / fps
    v, vdot = forward_differences(q, dt, PoseLayout.of(body))
    frames = np.arange(len(q) - 2)
    if alignment == "centred":
        frames = frames + 1
        v_at = 0.5 * (v[:-1] + v[1:])
    else:
        v_at = v[:-1]
    return Kinematics(frames, frames * dt, body.normalize_q(q[frames]), v_at, vdot)


def gravity_vector(up: np.ndarray, g: float = STANDARD_GRAVITY) -> np.ndarray:
    up = np.asarray(up, float)
    return -g * up / np.linalg.norm(up)


def _wrench_function(body: Body3D) -> ca.Function:
    """(q, v, vdot, gravity) -> (root wrench without contact (6), its map by the contact
    forces (6 x 3 Nc), contact points (3 x Nc), their velocities)."""
    nc = len(body.contact_point_names)
    q, v, vdot = ca.SX.sym("q", body.n_q), ca.SX.sym("v", body.n_v), ca.SX.sym("vdot", body.n_v)
    g, f = ca.SX.sym("gravity", 3), ca.SX.sym("f", 3, nc)
    _, force, torque = body.inverse_dynamics(q, v, vdot, f, g)
    wrench = ca.vertcat(force, torque)
    zero = ca.SX.zeros(3, nc)
    w0 = ca.substitute(wrench, f, zero)
    B = ca.substitute(ca.jacobian(wrench, ca.vec(f)), f, zero)
    return ca.Function("contact_wrench", [q, v, vdot, g],
                       [w0, B, body.contact_points(q), body.contact_velocities(q, v)],
                       ["q", "v", "vdot", "gravity"], ["root0", "maps", "points", "velocities"])


NEAR_GROUND = 0.3  # m


def contact_data(body: Body3D, kin: Kinematics, up: np.ndarray, near_ground: float = NEAR_GROUND) -> ContactData:
    """Per-frame root wrench without contact, its linear map by the contact forces, and
    the contact points' positions and velocities.

    Only points that come within ``near_ground`` (along ``up``) of the lowest contact point
    of some frame are kept: the others never get near any plausible ground (the law's
    distance gate is h(-60 d) < 1e-7 beyond 0.13 m), and dropping them makes the
    estimation several times cheaper."""
    n = len(kin.frames)
    nc = len(body.contact_point_names)
    mapped = _wrench_function(body).map(n)
    w0, B, C, Cdot = mapped(kin.q.T, kin.v.T, kin.vdot.T, np.tile(gravity_vector(up), (n, 1)).T)
    maps = np.asarray(B).reshape(6, 3 * nc, n, order="F").transpose(2, 0, 1)
    points = np.asarray(C).reshape(3, nc, n, order="F").transpose(2, 1, 0)
    velocities = np.asarray(Cdot).reshape(3, nc, n, order="F").transpose(2, 1, 0)
    up = np.asarray(up, float) / np.linalg.norm(up)
    heights = points @ up
    keep = np.flatnonzero(np.any(heights - heights.min(axis=1, keepdims=True) < near_ground, axis=0))
    columns = (3 * keep[:, None] + np.arange(3)).ravel()
    return ContactData(kin.t, np.asarray(w0).T, maps[:, :, columns], points[:, keep], velocities[:, keep],
                       body.total_mass, up, keep)


@dataclass(frozen=True)
class Forces:
    """Everything the estimate implies per output frame (SI, world frame)."""

    contact: np.ndarray           # (T', Nc, 3) N
    foot_force: dict              # "left"/"right" -> (T', 3) N, sum over that foot's points
    foot_cop: dict                # "left"/"right" -> (T', 3) m, NaN while unloaded
    root_force: np.ndarray        # (T', 3) N with the contact model
    root_torque: np.ndarray       # (T', 3) N m about the pelvis origin
    root_force_no_contact: np.ndarray
    root_torque_no_contact: np.ndarray
    joint_torques: np.ndarray     # (T', 23) N m


# the ground reaction "on a foot" is everything below the knee: the sole points and the
# ring around the distal end of the shank (the ankle), which touches the ground whenever
# the foot rolls onto its edge or the ground sits above the soles
FOOT_SEGMENTS = {"left": ("l_foot", "l_shank"), "right": ("r_foot", "r_shank")}
COP_MIN_FORCE = 0.02  # fraction of body weight below which a foot counts as unloaded


def forces(body: Body3D, kin: Kinematics, data: ContactData, env: Environment,
           law: ContactLaw = ContactLaw()) -> Forces:
    """Contact forces, per-foot ground reaction and centre of pressure, root wrench with and
    without contact, and joint torques for the estimated environment."""
    theta = theta_from_environment(env, data.up)
    kept = contact_forces(data, theta, law)
    wrench = data.root0 + np.einsum("tij,tj->ti", data.maps, kept.reshape(len(kept), -1))
    n = len(kin.frames)
    contact = np.zeros((n, len(body.contact_point_names), 3))
    contact[:, data.point_index] = kept
    points = np.asarray(body.contact_points.map(n)(kin.q.T)).reshape(3, -1, n, order="F").transpose(2, 1, 0)
    tau = body.inverse_dynamics.map(n)(kin.q.T, kin.v.T, kin.vdot.T,
                                       contact.transpose(2, 1, 0).reshape(3, -1, order="F"),
                                       np.tile(gravity_vector(data.up), (n, 1)).T)[0]
    segments = np.array(body.contact_point_segments)
    foot_force, foot_cop = {}, {}
    weight = body.total_mass * STANDARD_GRAVITY
    for side, names in FOOT_SEGMENTS.items():
        mask = np.isin(segments, names)
        total = contact[:, mask].sum(axis=1)
        normal_load = contact[:, mask] @ env.normal
        foot_force[side] = total
        with np.errstate(invalid="ignore", divide="ignore"):
            cop = np.einsum("tp,tpi->ti", normal_load, points[:, mask]) / normal_load.sum(axis=1, keepdims=True)
        cop = cop - np.outer(cop @ env.normal - env.offset, env.normal)  # onto the plane
        cop[normal_load.sum(axis=1) < COP_MIN_FORCE * weight] = np.nan
        foot_cop[side] = cop
    return Forces(contact, foot_force, foot_cop, wrench[:, :3], wrench[:, 3:], data.root0[:, :3],
                  data.root0[:, 3:], np.asarray(tau).T)
