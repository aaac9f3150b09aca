"""From a pose sequence of the 12-part body to contact data: velocities and accelerations
at the frames the model is evaluated at, and per frame the root wrench without contact and
its linear map by the contact forces (the input of :mod:`problems.contact.fit`).

Frames and differences. ``ocp.differences`` gives forward differences v[t] (frames t,
t+1) and vdot[t] = (v[t+1] - v[t]) / dt, which explicit Euler inverts exactly. vdot[t] is
a centred second difference about frame t+1, so the model is evaluated there ("centred"
pairing, the default): q[t+1], v = (v[t] + v[t+1]) / 2, vdot[t]. The thesis pairs vdot[t]
with (q[t], v[t]) ("euler"); on sampled continuous motion that lags the acceleration by
one frame and biases the damping by O(dt) (measured with the bouncing ball,
``problems.contact.bouncing_ball``: +85 % in dN at 200 Hz), while the centred pairing is second
order. Either way the output frames are the ones the model is evaluated at.

Root wrench. ``Body3D.inverse_dynamics`` is linear in the contact forces, so per frame it
is evaluated once without contact (``root0``) and differentiated once by the stacked
contact forces (``maps``); ``problems.contact.fit`` then only evaluates the contact law.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics.body3d import Body3D
from dynamics.gravity import gravity_vector
from ocp.differences import PoseLayout, aligned
from problems.contact.data import ContactData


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
    """Velocities and accelerations of a pose sequence q (T, n_q) sampled at ``fps``
    (:func:`ocp.differences.aligned`), with unit quaternions at the output frames."""
    dt = 1.0 / fps
    at = aligned(q, dt, PoseLayout.of(body), alignment)
    return Kinematics(at.frames, at.frames * dt, body.normalize_q(at.q), at.v, at.vdot)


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
