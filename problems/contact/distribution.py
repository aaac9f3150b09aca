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

Impulse-momentum. Frame by frame the forces cannot meet the clip's balance where the motion
needs a pull: over the clip the mean needed normal force is m g + m (v_end - v_start) /
duration, but a frame whose needed force points into the ground gets nothing, so the
others' surplus is never paid back. On the shared DeepMimic run (``deepmimic_run`` in
``validation.json``) that made the reported mean 1.184 body weights against the needed
0.975: +0.174 from 29 frames that need a pull (the two flight frames before each touch-down
need -0.69 and -1.36 m g, the soles 66-102 mm above the plane: the recording's pelvis drops
5 cm in the frame after the apex, 9 times a free fall's first 5.4 mm), +0.039 from the 18
frames inside the recording's pose jumps (each touch-down; needed 1.97, reported 2.23 m g:
the least squares trades force for torque there), -0.004 elsewhere. Any frame-by-frame
pushing contact shares the first part: matching the needed force wherever it pushes gives
1.148 over the whole clip (1.003 over the estimated frames,
``pushing_contact_bound_mean_vertical_bw``). So the forces of
all frames are solved together, subject to the balance (``IMPULSE``): the summed normal
force over the frames equals the needed one. Its multiplier shifts every frame's needed
force along the normal by the same amount over the frame's weight (the KKT condition of
the weighted least squares; the torque rows are untouched), found by Brent's method on a
1-D monotone function, one pass of the per-frame problems per evaluation.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, nnls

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

IMPULSE = True
"""Whether the reported forces meet the clip's impulse-momentum balance (module docstring).
On: the run's reported mean is the needed 0.975 m g (was 1.184); on the other clips of
``python -m problems.contact_validation`` it moves by at most 0.033 m g (the few-contact jump
0.202 -> 0.235, its truth 0.326) and every criterion holds as before (OpenSim walk r
0.995/0.997, RMS 4.9/3.7 %, swing 0.2/0.0 %, unchanged)."""
UNTRUSTED_WEIGHT = 1e-3
"""Weight in the least squares of a frame inside a pose jump of the recording
(``problems.mocap.glitches``; no force explains its needed wrench, so the balance's gap is
taken there first). On the DeepMimic run, weights 1 / 0.1 / 0.01 / 0.001 change the other
frames' normal force by at most 0.326 / 0.141 / 0.023 / 0.003 m g and leave a reported
explained fraction (estimated frames) of 0.628 / 0.703 / 0.739 / 0.742 (0.742 without the
balance); the jump frames then carry 0.29 and 1.41 m g at each touch-down (were 1.27 and
3.18). On the built run with plates the one jump frame (needed -0.11, plate 0.95, was 0.42
m g) carries 0 and the rest of the gap moves the others: mean ratio to the plates 1.013 ->
1.008, right-foot RMS error 15.3 -> 16.2 % of m g. Clips without pose jumps weight every
frame alike."""
IMPULSE_TOL_BW = 1e-6
"""Body weights: the multiplier's tolerance (the summed normal force then meets the needed
one within this times the number of contact frames)."""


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
               contact_speed: float = CONTACT_SPEED, friction: float = FRICTION,
               impulse: bool = IMPULSE, untrusted: np.ndarray | None = None,
               untrusted_weight: float = UNTRUSTED_WEIGHT) -> np.ndarray:
    """Contact forces (T, Nc, 3) in N (module docstring): per frame the pushing forces
    within the friction pyramid that best supply the needed root wrench, spread over the
    points by their contact confidence; with ``impulse`` (default) subject to the clip's
    impulse-momentum balance (``IMPULSE``): the frames' targets shifted along the normal by
    one multiplier over each frame's weight (1, ``untrusted_weight`` at the ``untrusted``
    frames, bool (T,)) so that the summed normal force is the needed one."""
    weight = data.mass * STANDARD_GRAVITY
    frames = _frame_problems(data, env, law, contact_speed, friction)
    normal = np.asarray(env.normal, float)
    per_frame = np.ones(data.n_frames) if untrusted is None else np.where(untrusted, 1.0 / untrusted_weight, 1.0)

    solved: dict = {}  # shift -> forces: Brent's method evaluates its bracket again

    def forces_at(shift: float) -> np.ndarray:
        if shift not in solved:
            solved[shift] = _solve(frames, data, shift * weight * np.outer(per_frame, normal))
        return solved[shift]

    if not impulse or not frames:
        return forces_at(0.0)
    needed = float(np.sum(data.root0[:, :3] @ normal)) / weight  # body weights x frames
    if needed <= 0.0:  # the clip falls faster than g on average: no pushing force meets it
        return np.zeros_like(data.points)

    def excess(shift: float) -> float:
        return float(np.sum(forces_at(shift) @ normal)) / weight - needed

    # the summed normal force is non-increasing in the multiplier (that of a convex
    # problem): bracket its root, first at the step that would close the gap if every
    # loaded frame followed its shifted target, then by doubling; then Brent's method
    loaded = np.sum(forces_at(0.0) @ normal, axis=1) > IMPULSE_TOL_BW * weight
    first = excess(0.0)
    if abs(first) <= IMPULSE_TOL_BW * data.n_frames:
        return forces_at(0.0)
    step = 1.5 * first / max(float(np.sum(per_frame[loaded])), 1.0)
    while np.sign(excess(step)) == np.sign(first):
        step *= 2.0
    shift = brentq(excess, 0.0, step, xtol=IMPULSE_TOL_BW * untrusted_weight, rtol=1e-12)
    return forces_at(shift)


def _frame_problems(data: ContactData, env: Environment, law: ContactLaw, contact_speed: float,
                    friction: float) -> list:
    """Per frame with a point above the confidence floor: (frame, active points, the
    non-negative least-squares matrix over the pyramid edges of those points)."""
    weight = data.mass * STANDARD_GRAVITY
    scale = wrench_scale()
    edges = friction_edges(env.normal, friction)
    conf = confidence(data, env, law, contact_speed)
    n_points = data.n_points
    frames = []
    for t in range(data.n_frames):
        # points below the confidence floor carry nothing (their weight would allow at most
        # 1e-4 of m g): left out, which keeps each problem small
        active = np.flatnonzero(conf[t] > CONFIDENCE_FLOOR)
        if len(active) == 0:
            continue
        maps = (data.maps[t] * scale[:, None]).reshape(6, n_points, 3)[:, active]
        along_edges = np.einsum("rpi,ik->rpk", maps, edges).reshape(6, 4 * len(active))
        s = np.repeat(SPREAD_SCALE * weight * conf[t, active], 4)
        frames.append((t, active, np.vstack([along_edges, np.diag(1.0 / s)]), edges))
    return frames


def _solve(frames: list, data: ContactData, shift: np.ndarray) -> np.ndarray:
    """The forces of ``_frame_problems`` for the needed root force less ``shift`` (T, 3) N."""
    scale = wrench_scale()
    out = np.zeros_like(data.points)
    target = data.root0.copy()
    target[:, :3] -= shift
    for t, active, matrix, edges in frames:
        rhs = np.concatenate([-target[t] * scale, np.zeros(4 * len(active))])
        alpha, _ = nnls(matrix, rhs, maxiter=50 * matrix.shape[1])
        out[t, active] = (edges @ alpha.reshape(len(active), 4).T).T
    return out
