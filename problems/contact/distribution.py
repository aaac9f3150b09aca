"""Contact forces that satisfy the equations of motion at every frame, placed by the law.

Why. The contact law (``dynamics.contact``) is a function of where the contact points are
and how they move. A stance foot is nearly still, so the law's force on it is nearly
constant: it cannot follow the loading, the double hump and the unloading of a walking
stance, which the body's centre of mass drives, not the foot. Measured on the OpenSim walk
(``python -m problems.contact_validation``, ``force_plates`` in ``validation.json``): the root force the motion needs without contact
(the whole-body Newton-Euler balance of the fitted poses, 6 Hz smoothing) follows the
plates' total vertical force with r = 0.94 (RMS 4.6 % of body weight), the law's total only
with r = 0.16, whatever the smoothing (``--smoothing-hz`` 16 and 30: needed r 0.91 and 0.86, law r 0.17). So
the shape is in the motion, not in the law: the smoothing does not smear it, the law does.

What. At every frame the contact forces are the ones that supply the needed root wrench
(``w0 + B f = 0``; force in N and torque about the pelvis in N m, compared 1 N : 1 N m as
in the objective) as closely as possible, pushing only and within a friction pyramid of
coefficient ``FRICTION`` (4 edges, so every force is a non-negative combination of them),
and among equally good solutions the one of least weighted size sum |alpha_p / s_p|^2.
The weight of point p is its contact confidence::

    s_p = SPREAD_SCALE m g h(-a d_p) exp(-(|v_t,p| / CONTACT_SPEED)^2)

the law's distance gate at the estimated plane (a = the law's distance gain, 60 1/m)
times a no-slip factor: a point that carries load rests on the ground, a point that slides
at more than ``CONTACT_SPEED`` is a swinging foot passing near the ground. Without the
no-slip factor the swing foot of the OpenSim walk, whose fitted sole passes 0-0.8 cm below
the estimated plane in late swing (the law's plane sits 1.5 cm above the loaded soles), still
carries 4.0 % of body weight on average; with it 0.2 % (one-off measurement on the poses
of ``problems.contact``: its lowest point moves at 0.7-3.4 m/s then; the swing mean is
``swing_mean_bw`` in ``validation.json``).

Each frame is one non-negative least-squares problem (``scipy.optimize.nnls``) of
4 x (points near the ground) unknowns. The law's plane and parameters (``problems.contact.fit``)
still decide where the ground is and which points can touch it; this step decides how much
each carries. It is the kinematics-only scheme of Fluit et al. (2014): contact forces
solved per frame against the whole-body dynamics, bounded by each contact point's
proximity to the ground and its velocity.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from dynamics.contact import ContactLaw, h
from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import ContactData, Environment, horizontal_axes
from problems.contact.objective import wrench_scale

FRICTION = 1.0
"""Friction coefficient of the pyramid the forces stay in: generous (shoe on floor 0.6-1),
so that friction never decides the split; measured on the OpenSim walk, 0.6 and 1.0 give
the same per-foot vertical forces within 0.1 % of body weight."""
CONTACT_SPEED = 0.5
"""m/s: the tangential speed at which a contact point's confidence drops to 1/e. Points
resting on the ground move < 0.1 m/s in the fitted walks, swing feet near the ground
0.7-3.4 m/s; 0.25, 0.5 and 1.0 m/s give per-foot correlations within 0.001 on the OpenSim walk."""
CONFIDENCE_FLOOR = 1e-6
"""Points of lower confidence (far above the plane, or sliding fast) carry no force."""
SPREAD_SCALE = 100.0
"""s_p is ``SPREAD_SCALE`` m g times the confidence: the size term then decides how the
needed wrench is shared between the points that can touch, not how much of it is supplied
(a force of m g on a point of confidence 1 costs as much as a 1 % body-weight residual).
With scale 1 a tumbling, sliding body (tests/contact/test_contact_uncertainty.py) is
under-supplied by 5.5 % of m g; on the OpenSim walk scale 1 gives per-foot RMS errors of
5.0 / 4.1 % of body weight, scale 100 4.9 / 3.6 %."""


def confidence(data: ContactData, env: Environment, law: ContactLaw = ContactLaw(),
               contact_speed: float = CONTACT_SPEED) -> np.ndarray:
    """Per frame and point (T, Nc), in [0, 1]: the law's distance gate at the plane of
    ``env`` times the no-slip factor exp(-(tangential speed / contact_speed)^2)."""
    n = np.asarray(env.normal, float)
    d = data.points @ n - env.offset
    normal_speed = data.velocities @ n
    tangential = np.linalg.norm(data.velocities - normal_speed[..., None] * n, axis=2)
    return h(-law.distance_gain * d) * np.exp(-(tangential / contact_speed) ** 2)


def friction_edges(normal: np.ndarray, friction: float = FRICTION) -> np.ndarray:
    """The 4 edges (3, 4) of the friction pyramid about ``normal`` (unit), not normalised."""
    e1, e2 = horizontal_axes(normal)
    n = np.asarray(normal, float)
    return np.stack([n + friction * e1, n - friction * e1, n + friction * e2, n - friction * e2], axis=1)


def distribute(data: ContactData, env: Environment, law: ContactLaw = ContactLaw(),
               contact_speed: float = CONTACT_SPEED, friction: float = FRICTION) -> np.ndarray:
    """Contact forces (T, Nc, 3) in N (module docstring): per frame the pushing forces
    within the friction pyramid that best supply the needed root wrench, spread over the
    points by their contact confidence."""
    weight = data.mass * STANDARD_GRAVITY
    scale = wrench_scale()
    edges = friction_edges(env.normal, friction)
    conf = confidence(data, env, law, contact_speed)
    out = np.zeros_like(data.points)
    n_points = data.n_points
    for t in range(data.n_frames):
        # points below the confidence floor carry nothing (their weight would allow at most
        # 1e-4 of m g): left out, which keeps each problem small
        active = np.flatnonzero(conf[t] > CONFIDENCE_FLOOR)
        if len(active) == 0:
            continue
        maps = (data.maps[t] * scale[:, None]).reshape(6, n_points, 3)[:, active]
        along_edges = np.einsum("rpi,ik->rpk", maps, edges).reshape(6, 4 * len(active))
        s = np.repeat(SPREAD_SCALE * weight * conf[t, active], 4)
        matrix = np.vstack([along_edges, np.diag(1.0 / s)])
        rhs = np.concatenate([-data.root0[t] * scale, np.zeros(4 * len(active))])
        alpha, _ = nnls(matrix, rhs, maxiter=50 * matrix.shape[1])
        out[t, active] = (edges @ alpha.reshape(len(active), 4).T).T
    return out
