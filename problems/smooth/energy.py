"""The smoothing energy of SPEC section 6 (thesis (6.2)-(6.23)) as small casadi Functions
of a few consecutive frames, to be mapped over a sequence.

Unknowns: poses ``q_t`` (``Body3D`` coordinates, 35 per frame; the body's Functions
renormalise quaternions before use) and the environment

    theta = (ground_a, ground_b, offset, gravity_a, gravity_b, log kn, log gn, log g_tan)

ground normal ``n = plane_normal(ground_a, ground_b, up)`` (the file's ``up`` tilted by two
angles, :func:`problems.contact.data.plane_normal`), plane ``n . p = offset`` (m), gravity
``STANDARD_GRAVITY (m/s^2) * dir_g`` with ``dir_g = -plane_normal(gravity_a, gravity_b, up)``, and the
contact law's kn (1/s^2), gn, g_tan (1/s) by their logarithms (the energy is nearly flat in
them, and a Newton step in kn itself overshoots by tens of units; in the logarithms it is a
factor). The last three act only with ``ContactConstants(model="law")``.

Contact forces: by default (``model="distributed"``) the per-point forces are eliminated
in closed form under a Gaussian prior gated by each point's height and slip
(:mod:`problems.smooth.forces`, which says why: the law leaves 27-51 % of body weight
as root force on clean walks at the true ground); with ``model="law"`` the spring law
(6.2)-(6.7) gives them.

Velocities and accelerations are the forward differences of :mod:`ocp.differences` (``v_t`` from frames t, t+1;
``vdot_t`` from t, t+1, t+2), so the inverse dynamics of frame t (t = 0 .. T-3) is a Function of three frames.

Terms (values summed over frames; forces and torques per unit body mass, see
:mod:`problems.smooth.weights`):

* ``data``   (6.23): sum_j w_tj (n+3)/2 log(1 + |p_j(q_t) - y_tj|^2 / (n sigma_e^2)); with
  ``root_relative`` (6.22) both sides are taken relative to the pelvis.
* ``quat``   (6.21): a_q sum (|q|^2 - 1)^2 over the 6 quaternions of each frame.
* ``penetration`` (6.12): a_d sum exp(-b d(p)) over all contact points of each frame.
* ``pelvis`` (6.15): (d(pelvis) - d0)^2 / (2 sigma_d^2).
* ``slide``  (6.13)-(6.14): sum |(I - n n^T) pdot|^2 / (2 sigma_pdot^2) shat, frames 0..T-2.
* ``root``   (6.9): |r_f|^2 / (2 sigma_rf^2) + |r_tau|^2 / (2 sigma_rtau^2), frames 0..T-3
  (distributed model: plus the force prior, 1/2 r0^T K^-1 r0 of :mod:`problems.smooth.forces`,
  with (r_f, r_tau) the whitened residual that has this form).
* ``torque_smooth`` (6.10): sum_i (tau_i,t - tau_i,t-1)^2 / (2 sigma_dtau_i^2), t = 1..T-3.
* ``gravity`` (6.16): (n . dir_g + 1)^2 / (2 sigma_g^2), once; for a pelvis-relative track
  (not in the thesis) plus a prior of gravity along the file's nominal ``up``,
  |up x dir_g|^2 / (2 sigma_up_relative^2) = sin^2(angle) / (2 sigma^2): such a track
  carries no global trajectory, so nothing in the data says where gravity points, and E_g
  lets ground and gravity tilt together onto the feet's own attitude (the DeepMimic jump's
  soles are rolled 5-10 deg in the source: 10.75 deg at 547ac2c; 60 frames of the corrupted
  jump, 60 iterations: 13.6 deg without the prior, 10.2 deg with sigma 1 deg, 0.60 deg with
  the default 0.1 deg, MPJPE 39.3 / 38.7 / 38.4 mm). Not for world-frame
  tracks: there the trajectory observes gravity, and the prior would bias a tilted world
  (the round trip's 3 deg: 0.74 -> 1.60 deg with it). A world-frame track's gravity is tied to
  the normal at second order too, ``Weights.sigma_g_tie_world`` (not in the thesis; why:
  :data:`problems.smooth.weights.SIGMA_G_TIE_WORLD`).
* ``support`` (not in the thesis): a_s log(1 + h+^2 / s^2) per frame, h+ the smooth
  positive part of the frame's lowest contact point height over the plane
  (:func:`support_term`; a_s = ``Weights.a_support`` on pelvis-relative tracks,
  ``a_support_world`` on world-frame ones; s = ``support_height``). Why: a pelvis-relative
  track leaves the root's global trajectory to the energy, and a ballistic flight (the
  pelvis on a parabola with -g) needs no contact force and almost no root force, while a
  contact motion leaves some unilateral root force (its kinematics are never exactly
  consistent): the energy preferred flying. Corpus opensim_gait2354_walk-relative, one
  stage at 60 Hz, without the term: first 0.6 s, one flight of the whole cut (pelvis
  85 -> 125 -> 83 cm, g t^2 / 8 = 44 cm), E 4612 against 9059 at a grounded solve; first
  second, two hops of 7 and 16 cm (E_root 61, at the clean clip's fit and true ground
  7613); the 2 s corpus clips ended 1.2-3.1 m above their planes. A frame whose lowest
  point touches costs about nothing; a frame in the air a_s log(1 + h^2/s^2), growing only
  as the logarithm of the height. Not a constraint: which frames leave the ground is the
  energy's choice, but with the smoother's a_s (100 per frame at 30 Hz) a run's real
  10 cm flights of 4-5 frames are flattened onto the ground too (the DeepMimic run,
  relative, first second: no frame above 0.2 cm), as nothing on a relative track tells a
  short flight from a grounded frame except the dynamics, which both satisfy. With
  ``Weights.support_speed`` v0 (the smoother's default, :data:`problems.smooth.weights.SUPPORT_SPEED`)
  the term of frame t is divided by 1 + v^2 / v0^2, v the tangential speed (frames t, t+1)
  of its lowest point (:func:`gated_support_term`; frames 0 .. T-2, in ``pair``): a point
  that holds the body up does not slide, while in a flight the lowest sole swings at
  several m/s, so that frame's term nearly vanishes and the flight may leave the plane.
* ``gravity`` also holds, when a start plane is given (``build_energy``'s ``tilt_prior``; not
  in the thesis), the ground normal near the start plane's normal n0 (the robust plane through
  the kinematic fit's stance soles, :mod:`problems.smooth.ground`: estimated from the data,
  not given): |n0 x n|^2 / (2 sigma_tilt^2). Why: the lateral tilt is a flat direction of the
  energy (friction absorbs a tilted gravity, the feet are 20 cm apart) and the energy itself
  preferred a 7 deg tilt on the corpus walk while the start plane was 0.34-1.58 deg off
  (smooth-feet's measurement on 1 s corpus cuts; numbers in :data:`problems.smooth.weights.SIGMA_TILT`).
* ``pose`` (not in the thesis): sum over the joint coordinates (every coordinate but the
  root's position and orientation) of (q_tk - qbar_tk)^2 / (2 sigma_pose^2), qbar the
  kinematic fit. Weak (sigma_pose 0.1 per quaternion component, about 11 degrees, at
  30 Hz) so that observed joints follow their data, but it holds joints without data near
  the fit's interpolated or neutral pose, which E_root alone lets swing (the corrupted
  jump's dropped left foot rose to 0.85 m), and it bounds the energy's flat directions
  (ankle pronation, for instance, is barely seen by collinear foot points).
* ``foot`` (not in the thesis; ``ContactConstants.foot``, off by default): the load-weighted foot terms of
  :mod:`problems.smooth.foot_terms`, 1/2 |e_t|^2 over frames 0..T-3 from the distributed model's forces: a loaded
  sole point does not slide and sits on the plane (``foot`` and ``foot_inverse`` Functions of the residual vector,
  as ``dynamics`` and ``inverse``; the Gauss-Newton Hessian models them by J^T J).
* ``force_smooth`` (not in the thesis; ``FootTerms.sigma_dforce``, the smoother's default):
  sum_feet |F_t - F_t-1|^2 / (2 sigma_dforce^2) of each foot's total contact force F (per
  unit mass) of the distributed model, t = 1..T-3: the torque smoothness (6.10) extended to
  the feet's forces, so that a foot is not loaded in one frame
  (:func:`problems.smooth.foot_terms.foot_force_channels`: the channels sit below the
  torques in ``tau_scaled``, and every consumer of its differences prices them alike).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from dynamics.body3d import Body3D
from dynamics.gravity import STANDARD_GRAVITY
from ocp.differences import PoseLayout, velocity_function
from problems.contact.data import plane_normal
from problems.smooth.contact_split import ContactSplit, contact_split, distributed_dynamics
from problems.smooth.weights import ContactConstants, Weights

ROOT_COORDINATES = 7
"""The root's position (3) and orientation quaternion (4) lead every pose (``Body3D``); the
pose prior leaves them free."""
THETA_NAMES = ("ground_a", "ground_b", "offset", "gravity_a", "gravity_b", "log_kn", "log_gn", "log_g_tan")
TERM_NAMES = ("data", "quat", "penetration", "pelvis", "support", "slide", "root", "torque_smooth", "gravity", "pose",
              "foot", "force_smooth")


def sigmoid(x, zeta: float):
    """s(x; zeta) = (1 + tanh(zeta x / 2)) / 2 (6.2), casadi or numpy."""
    tanh = ca.tanh if isinstance(x, (ca.SX, ca.MX, ca.DM)) else np.tanh
    return 0.5 * (1 + tanh(0.5 * zeta * x))


def environment(theta, up: np.ndarray):
    """(normal, offset, gravity vector (m/s^2), kn, gn, g_tan) of theta (casadi or numpy)."""
    normal = plane_normal(theta[0], theta[1], up)
    gravity = -STANDARD_GRAVITY * plane_normal(theta[3], theta[4], up)
    exp = np.exp if isinstance(theta, np.ndarray) else ca.exp
    return normal, theta[2], gravity, exp(theta[5]), exp(theta[6]), exp(theta[7])


def contact_force(p, pdot, normal, offset, kn, gn, g_tan, c: ContactConstants = ContactConstants()):
    """Contact force per unit body mass (m/s^2) at points p (3 x N, m) moving with pdot
    (3 x N, m/s), (6.4)-(6.7): f = s(-d; zeta_n) s(l_n; zeta_s) l_n n - ghat (I - n n^T) pdot
    with l_n = kn (rest - d) - gn n.pdot and the friction cap of (6.6). casadi SX/MX."""
    d = ca.mtimes(normal.T, p) - offset
    speed_n = ca.mtimes(normal.T, pdot)
    l_n = kn * (c.rest - d) - gn * speed_n
    fn = sigmoid(-d, c.zeta_n) * sigmoid(l_n, c.zeta_s) * l_n            # 1 x N, along n
    tangential = pdot - ca.mtimes(normal, speed_n)                        # 3 x N
    speed_t = ca.sqrt(ca.sum1(tangential**2) + c.eps**2)
    fn_norm = ca.sqrt(fn**2 + c.eps**2)
    xi = sigmoid(g_tan * speed_t - c.a_tan * fn_norm, c.zeta_tan)
    g_hat = (1 - xi) * g_tan + xi * c.a_tan * fn_norm / (c.eps_tan + speed_t)
    return ca.mtimes(normal, fn) - ca.repmat(g_hat, 3, 1) * tangential


@dataclass(frozen=True)
class EnergyFunctions:
    """The per-window Functions of one stage (all SX inside; call them with MX to map).

    frame(q, theta, y, w) -> [data, quat, penetration, pelvis]        one frame
    pair(q0, q1, theta) -> slide (plus the gated support term)       frames t, t+1
    support_pair(q0, q1, theta) -> that gated support term (None: ungated, in ``frame``)
    dynamics(q0, q1, q2, theta) -> [root, tau_scaled (23 + 3 per foot with the feet's force
        channels), tau (23) N m, root_force (3) N,
        root_torque (3) N m, f_contact (3 x Nc) N]                      frames t..t+2
    gravity(theta) -> gravity term
    pose(q, qbar) -> pose prior term                                  one frame
    inverse(q, v, vdot, theta) -> the outputs of ``dynamics`` from one frame's differences
    velocity(q, q_next, dt) -> v (:func:`ocp.differences.velocity_function`); dt the step (s);
    mass: the body's mass (kg).
    split: the distributed model's window split at its contact forces
    (:mod:`problems.smooth.contact_split`; None unless ``build_energy``'s ``split``, and with the law).
    pose_curvature: the constant diagonal Hessian of ``pose`` (n_q).
    ``tau_scaled`` = tau / (mass sigma_dtau) so that the smoothness term is half the squared
    differences of consecutive columns. With the distributed contact model ``root_force``
    and ``root_torque`` are the whitened residual (mass S^(1/2) L^-1 r0,
    :mod:`problems.smooth.forces`), not the physical one (recompute it by
    ``Body3D.inverse_dynamics`` with ``f_contact``). ``y`` is 3 x J (NaN-free), ``w`` J weights.
    """

    frame: ca.Function
    pair: ca.Function
    dynamics: ca.Function
    gravity: ca.Function
    pose: ca.Function
    pose_curvature: np.ndarray
    columns: tuple[int, ...]
    inverse: ca.Function
    velocity: ca.Function
    dt: float
    mass: float
    foot: ca.Function | None = None
    foot_inverse: ca.Function | None = None
    support_pair: ca.Function | None = None
    split: ContactSplit | None = None


def build_energy(body: Body3D, names: tuple[str, ...], up: np.ndarray, rate_hz: float,
                 weights: Weights, root_relative: bool = False,
                 contact: ContactConstants = ContactConstants(),
                 contact_segments: tuple[str, ...] | None = None,
                 tilt_prior: tuple[float, float] | None = None, split: bool = False) -> EnergyFunctions:
    """The Functions of the energy (module docstring) at ``rate_hz`` for data of the joints
    ``names``; ``weights`` are given at their own rate and rescaled here.

    ``tilt_prior``: the start plane's tilts (ground_a, ground_b, rad) that the ground's
    normal is held near with ``weights.sigma_tilt`` (not in the thesis; None or sigma_tilt
    None: no such term).

    ``contact_segments``: the segments whose contact points the contact law acts on and the
    scene terms E_p, E_pdot sum over (None: all 88 points of ``Body3D``).

    ``split``: also the window split at the contact forces (``EnergyFunctions.split``, for
    ``Stage(split=True)``; distributed model only)."""
    w8 = weights.at_rate(rate_hz)
    dt = 1.0 / rate_hz
    up = np.asarray(up, float) / np.linalg.norm(up)
    mass = body.total_mass
    columns = tuple(body.landmark_names.index(n) for n in names)
    pelvis = body.landmark_names.index("pelvis")
    n_q, J = body.n_q, len(names)
    theta = ca.SX.sym("theta", len(THETA_NAMES))
    normal, offset, gravity, kn, gn, g_tan = environment(theta, up)

    active = [k for k, seg in enumerate(body.contact_point_segments)
              if contact_segments is None or seg in contact_segments]
    if not active:
        raise ValueError(f"no contact point on the segments {contact_segments!r}")

    # one frame: data, quaternion norm, penetration, pelvis height
    q = ca.SX.sym("q", n_q)
    y, w = ca.SX.sym("y", 3, J), ca.SX.sym("w", J)
    P = body.landmarks(q)
    model = P[:, list(columns)]
    if root_relative:
        model = model - ca.repmat(P[:, pelvis], 1, J)
    r2 = ca.sum1((model - y) ** 2).T
    n = w8.student_n
    data = ca.dot(w, (n + 3) / 2 * ca.log1p(r2 / (n * w8.sigma_e**2)))
    quat = w8.a_q * sum((ca.sumsqr(q[o:o + 4]) - 1) ** 2 for o in body.quaternion_offsets)
    C = body.contact_points(q)[:, active]
    heights = ca.mtimes(normal.T, C) - offset
    penetration = w8.a_d * ca.sum2(ca.exp(-w8.b * heights))
    pelvis_term = (ca.dot(normal, P[:, pelvis]) - offset - w8.d0) ** 2 / (2 * w8.sigma_d**2)
    a_support = w8.a_support if root_relative else w8.a_support_world
    gated = w8.support_speed is not None and a_support > 0
    support = support_term(heights, 0.0 if gated else a_support, w8.support_height, w8.support_softness)
    frame = ca.Function("smooth_frame", [q, theta, y, w], [data, quat, penetration, pelvis_term, support],
                        ["q", "theta", "y", "w"], ["data", "quat", "penetration", "pelvis", "support"])

    # two frames: tangential speed of contact points near the ground
    velocity = velocity_function(PoseLayout.of(body))
    q0, q1, q2 = (ca.SX.sym(f"q{i}", n_q) for i in range(3))
    v0 = velocity(q0, q1, dt)
    C0 = body.contact_points(q0)[:, active]
    Cdot0 = body.contact_velocities(q0, v0)[:, active]
    d0 = ca.mtimes(normal.T, C0) - offset
    tangential = Cdot0 - ca.mtimes(normal, ca.mtimes(normal.T, Cdot0))
    s = 0.5 * (1 + ca.tanh(-50 * d0))
    segments = [body.contact_point_segments[k] for k in active]
    shat = []
    for k, seg in enumerate(segments):
        same = [i for i, other in enumerate(segments) if other == seg]
        shat.append(s[k] / (0.1 + sum(s[i] for i in same)))
    slide = ca.dot(ca.vertcat(*shat), ca.sum1(tangential**2).T) / (2 * w8.sigma_pdot**2)
    support_pair = None
    if gated:
        # the support term of frame t weighed by its lowest point's tangential speed (module docstring)
        moving = gated_support_term(d0, ca.sum1(tangential**2), a_support, w8.support_height,
                                    w8.support_softness, w8.support_speed)
        support_pair = ca.Function("smooth_support_pair", [q0, q1, theta], [moving], ["q0", "q1", "theta"],
                                   ["support"])
        slide = slide + moving
    pair = ca.Function("smooth_pair", [q0, q1, theta], [slide], ["q0", "q1", "theta"], ["slide"])

    # three frames: inverse dynamics with contact, as a Function of (q_t, v_t, vdot_t, theta)
    v1 = velocity(q1, q2, dt)
    vdot = (v1 - v0) / dt
    qz, vz, az = ca.SX.sym("q", n_q), ca.SX.sym("v", body.n_v), ca.SX.sym("vdot", body.n_v)
    Cz = body.contact_points(qz)[:, active]
    Cdz = body.contact_velocities(qz, vz)[:, active]
    sig = ca.DM(w8.torque_sigmas(body.joint_torque_names))
    e_foot = None
    if contact.model == "law":
        f_contact = ca.SX.zeros(3, len(body.contact_point_names))
        f_contact[:, active] = mass * contact_force(Cz, Cdz, normal, offset, kn, gn, g_tan, contact)
        tau, root_force, root_torque = body.inverse_dynamics(qz, vz, az, f_contact, gravity)
        tau_scaled, split = tau / mass / sig, None
    else:
        # the distributed forces (problems.smooth.contact_split, also split at the forces)
        args = (body, active, qz, vz, az, Cz, Cdz, (normal, offset, gravity), mass, sig, w8, contact, up, rate_hz)
        d = distributed_dynamics(*args)
        f_contact, tau, tau_scaled, root_force, root_torque, e_foot = (
            d.f_contact, d.tau, d.tau_scaled, d.root_force, d.root_torque, d.e_foot)
        split = contact_split(*args[:5], theta, *args[5:]) if split else None
    root = (ca.sumsqr(root_force / mass) / (2 * w8.sigma_rf**2)
            + ca.sumsqr(root_torque / mass) / (2 * w8.sigma_rtau**2))
    outputs = ["root", "tau_scaled", "tau", "root_force", "root_torque", "f_contact"]
    # reduced by common-subexpression elimination: 39 900 -> 21 000 instructions per window
    inverse = ca.Function("smooth_inverse_dynamics", [qz, vz, az, theta],
                          ca.cse([root, tau_scaled, tau, root_force, root_torque, f_contact]),
                          ["q", "v", "vdot", "theta"], outputs)
    dynamics = ca.Function("smooth_dynamics", [q0, q1, q2, theta], inverse(q0, v0, vdot, theta),
                           ["q0", "q1", "q2", "theta"], outputs)
    foot_fn = foot_inverse = None
    if e_foot is not None:
        foot_inverse = ca.Function("smooth_foot_inverse", [qz, vz, az, theta], [ca.cse(e_foot)],
                                   ["q", "v", "vdot", "theta"], ["foot"])
        foot_fn = ca.Function("smooth_foot", [q0, q1, q2, theta], [foot_inverse(q0, v0, vdot, theta)],
                              ["q0", "q1", "q2", "theta"], ["foot"])
    n_dir = plane_normal(theta[3], theta[4], up)
    grav = (ca.dot(normal, -n_dir) + 1) ** 2 / (2 * w8.sigma_g**2)
    if root_relative:
        # a pelvis-relative track says nothing of where gravity points: along the nominal up
        grav = grav + ca.sumsqr(ca.cross(ca.DM(up), n_dir)) / (2 * w8.sigma_up_relative**2)
    if not root_relative and w8.sigma_g_tie_world is not None:
        # world-frame track: gravity on the normal at second order in their angle, not (6.16)'s fourth
        grav = grav + ca.sumsqr(ca.cross(normal, n_dir)) / (2 * w8.sigma_g_tie_world**2)
    sigma_tilt = w8.sigma_tilt if root_relative or w8.sigma_tilt_world is None else w8.sigma_tilt_world
    if tilt_prior is not None and sigma_tilt is not None:
        # the ground normal near the start plane's (fitted to the data's stance soles)
        start = plane_normal(float(tilt_prior[0]), float(tilt_prior[1]), up)
        grav = grav + ca.sumsqr(ca.cross(ca.DM(start), normal)) / (2 * sigma_tilt**2)
    gravity_fn = ca.Function("smooth_gravity", [theta], [grav], ["theta"], ["gravity"])
    curvature = np.r_[np.zeros(ROOT_COORDINATES), np.full(n_q - ROOT_COORDINATES, 1.0 / w8.sigma_pose**2)]
    qbar = ca.SX.sym("qbar", n_q)
    pose = ca.Function("smooth_pose", [q, qbar], [0.5 * ca.dot(ca.DM(curvature), (q - qbar) ** 2)],
                       ["q", "qbar"], ["pose"])
    return EnergyFunctions(frame, pair, dynamics, gravity_fn, pose, curvature, columns, inverse, velocity, dt, mass,
                           foot_fn, foot_inverse, support_pair, split)


def support_term(heights, a: float, s: float, tau: float):
    """The support term of one frame (not in the thesis; module docstring): ``heights`` 1 x N
    (casadi) of the contact points over the plane (m); weight ``a`` (per frame), height
    scale ``s`` (m) and softness ``tau`` (m).

    a log(1 + h+^2 / s^2) with h = -tau log sum_k exp(-d_k / tau) (a soft minimum, at most
    tau log N below the lowest point) and h+ = (h + sqrt(h^2 + tau^2)) / 2 (a smooth
    positive part, tau/2 at h = 0): twice differentiable, about 0 when the lowest point
    touches, and growing only as the logarithm of the height, so that a frame in the air
    costs a bounded amount."""
    h = -tau * ca.logsumexp(-heights.T / tau)
    h_plus = 0.5 * (h + ca.sqrt(h**2 + tau**2))
    return a * ca.log1p(h_plus**2 / s**2)


def gated_support_term(heights, speed2, a: float, s: float, tau: float, v0: float):
    """The support term of frame t weighed by how slowly its lowest point moves (not in the
    thesis; module docstring): ``heights`` 1 x N (casadi) of the contact points over the plane
    (m) at frame t, ``speed2`` 1 x N their squared tangential speeds (m^2/s^2, frames t, t+1),
    ``a``, ``s``, ``tau`` as :func:`support_term`, ``v0`` (m/s) the speed scale:
    :func:`support_term` / (1 + v^2 / v0^2), v^2 the squared speed averaged with the soft
    minimum's own weights softmax(-d_k / tau) (the lowest point's, to within tau)."""
    share = ca.exp(-heights.T / tau - ca.logsumexp(-heights.T / tau))
    return support_term(heights, a, s, tau) / (1 + ca.dot(share, speed2.T) / v0**2)


def sequence_energy(fns: EnergyFunctions, Q, theta, Y, W, QBAR) -> dict[str, object]:
    """Every term of the energy of a whole sequence: ``Q`` n_q x T (casadi, frames as
    columns), ``Y`` 3J x T, ``W`` J x T, ``QBAR`` n_q x T the pose prior's poses. Needs
    T >= 4 (one torque difference)."""
    T = Q.shape[1]
    if T < 4:
        raise ValueError(f"need at least 4 frames, got {T}")
    J = len(fns.columns)
    Ycols = ca.reshape(Y, 3, J * T)
    data, quat, pen, pelvis, support = fns.frame.map(T)(Q, theta, Ycols, W)
    slide = fns.pair.map(T - 1)(Q[:, :-1], Q[:, 1:], theta)
    if fns.support_pair is not None:
        # the gated support term sits in ``pair`` (its Hessian blocks); reported as support
        moving = fns.support_pair.map(T - 1)(Q[:, :-1], Q[:, 1:], theta)
        slide, support = slide - moving, ca.horzcat(support, moving)
    root, tau_scaled, *_ = fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta)
    diff = tau_scaled[:, 1:] - tau_scaled[:, :-1]
    n_tau = fns.dynamics.size1_out(2)         # below them: the feet's force channels (foot_terms)
    return {
        "data": ca.sum2(data), "quat": ca.sum2(quat), "penetration": ca.sum2(pen),
        "pelvis": ca.sum2(pelvis), "support": ca.sum2(support), "slide": ca.sum2(slide), "root": ca.sum2(root),
        "torque_smooth": 0.5 * ca.sumsqr(diff[:n_tau, :]), "gravity": fns.gravity(theta),
        "pose": ca.sum2(fns.pose.map(T)(Q, QBAR)),
        "foot": (0.5 * ca.sumsqr(fns.foot.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta))
                 if fns.foot is not None else ca.MX(0)),
        "force_smooth": 0.5 * ca.sumsqr(diff[n_tau:, :]),
    }


def student_t(r2, n: float, sigma: float):
    """(n + 3)/2 log(1 + r^2 / (n sigma^2)) for numpy ``r2`` (squared distances, m^2)."""
    return (n + 3) / 2 * np.log1p(np.asarray(r2) / (n * sigma**2))


def gravity_angle_deg(theta: np.ndarray, up: np.ndarray) -> float:
    """Angle (degrees) between the estimated gravity direction and -up."""
    g = -np.asarray(plane_normal(theta[3], theta[4], np.asarray(up, float)))
    return math.degrees(math.acos(float(np.clip(-g @ (np.asarray(up) / np.linalg.norm(up)), -1, 1))))
