"""The inverse dynamics of one smoother window with the distributed contact model
(:mod:`problems.smooth.forces`), built once for the energy and once split at its contact
forces, so that derivatives can be taken through that narrow interface.

Window residual (the stacked y of :func:`problems.smooth.hessian.window_functions`):
y(z) = S(z, F(w(z))) with z = (q, v, vdot, theta) (n_q + 2 n_v + 8 numbers),

* w(z) (``interface``): what the closed-form contact forces depend on: the root wrench
  per unit mass without contact r0 (6; m/s^2 and N m/kg), the active contact points (3 x N,
  m, column-major), the pelvis origin q[0:3] (m), the ground normal (3), the confidences
  c_k and, with ``ContactConstants.touch_height``, the touch factors (N each): 6 + 4N (+ N);
* F(w) (``forces``): :func:`problems.smooth.forces.distributed_forces`' whitened residual u
  (6) and per-point forces f (3 x N, m/s^2 per unit mass, column-major): 6 + 3N;
* S(z, F) (``residual``): the joint torques (and the feet's force channels) over
  mass sigma_dtau, the root force and torque per unit mass, the load-weighted foot
  residuals: what the energy's ``inverse`` and ``foot_inverse`` give, from the same
  expressions (:func:`distributed_dynamics` builds both), so the same numbers.

Why: every one of z's 101 directions passes through the contact forces' passes (each a 6 x 6
Cholesky over N points), which in forward mode were about half of the Jacobian dy/dz; F has
only 52 inputs at N = 8 (``python -m bench.smooth_split``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca

from problems.smooth.foot_terms import foot_force_channels, foot_residuals
from problems.smooth.forces import confidence, distributed_forces
from problems.smooth.weights import ContactConstants


@dataclass(frozen=True)
class ContactSplit:
    """interface(q, v, vdot, theta) -> w; forces(w) -> F; residual(q, v, vdot, theta, F) -> y
    (module docstring; SX Functions)."""

    interface: ca.Function
    forces: ca.Function
    residual: ca.Function


def distributed_dynamics(body, active: list[int], qz, vz, az, Cz, Cdz, environment: tuple, mass: float, sig,
                         w8, contact: ContactConstants, up, rate_hz: float, forces=None) -> SimpleNamespace:
    """The window's inverse dynamics with the distributed contact forces (SX): ``Cz``, ``Cdz``
    the active contact points and velocities of (qz, vz), ``environment`` (normal, offset,
    gravity vector), ``sig`` the torque sigmas, ``w8`` the weights at the stage's rate.
    ``forces``: None (the forces from the interface, as the energy has them) or an SX vector F
    (module docstring) standing for them. Returns interface (w), f_contact (3 x all points, N),
    tau (N m), tau_scaled, root_force (N), root_torque (N m), e_foot (None without foot terms)
    and y, the stacked residual."""
    normal, offset, gravity = environment
    n = len(active)
    f_contact = ca.SX.zeros(3, len(body.contact_point_names))
    # forces eliminated in closed form (problems.smooth.forces); root_force/root_torque
    # are the whitened residual S^(1/2) L^-1 r0 (times mass), whose E_root is the energy
    tau0, rf0, rt0 = body.inverse_dynamics(qz, vz, az, f_contact, gravity)
    dz = ca.mtimes(normal.T, Cz) - offset
    tangential_z = Cdz - ca.mtimes(normal, ca.mtimes(normal.T, Cdz))
    conf = confidence(dz, ca.sum1(tangential_z**2), contact)
    # only points on the ground carry load (problems.smooth.forces, Touch)
    touch = None if contact.touch_height is None else (
        0.5 * (1 + ca.tanh(-0.5 * contact.touch_zeta * (dz - contact.touch_height))))
    r0 = ca.vertcat(rf0, rt0) / mass
    interface = ca.vertcat(r0, ca.vec(Cz), qz[0:3], normal, conf.T, *([touch.T] if touch is not None else []))
    if forces is None:
        u, f_active, _ = distributed_forces(r0, Cz, qz[0:3], normal, conf, w8.sigma_rf, w8.sigma_rtau, contact, touch)
    else:
        u, f_active = forces[0:6], ca.reshape(forces[6:6 + 3 * n], 3, n)
    f_contact[:, active] = mass * f_active
    if forces is None:
        tau = body.inverse_dynamics(qz, vz, az, f_contact, gravity)[0]
    else:
        # linear in the forces: the motion's torques (r0's call) plus the forces' alone (no motion, no
        # gravity); one inverse dynamics in z instead of two (the same torques to rounding)
        still = ca.DM.zeros(body.n_v)
        tau = tau0 + body.inverse_dynamics(qz, still, still, f_contact, ca.DM.zeros(3))[0]
    root_force, root_torque = mass * w8.sigma_rf * u[0:3], mass * w8.sigma_rtau * u[3:6]
    e_foot = None
    if contact.foot is not None:
        # load-weighted foot terms (problems.smooth.foot_terms) from these forces
        e_foot = foot_residuals(f_active, dz, Cdz, ca.DM(up), contact.foot.at_rate(rate_hz))
    tau_scaled = tau / mass / sig
    if contact.foot is not None and contact.foot.sigma_dforce is not None:
        tau_scaled = ca.vertcat(tau_scaled, foot_force_channels(
            f_active, [body.contact_point_segments[k] for k in active], contact.foot.at_rate(rate_hz)))
    y = ca.vertcat(tau_scaled, root_force / mass, root_torque / mass, *([e_foot] if e_foot is not None else []))
    return SimpleNamespace(interface=interface, f_contact=f_contact, tau=tau, tau_scaled=tau_scaled,
                           root_force=root_force, root_torque=root_torque, e_foot=e_foot, y=y)


def contact_split(body, active: list[int], qz, vz, az, theta, Cz, Cdz, environment: tuple, mass: float, sig,
                  w8, contact: ContactConstants, up, rate_hz: float) -> ContactSplit:
    """The three Functions of the module docstring for the window of :func:`distributed_dynamics`
    (same arguments; ``theta`` the environment's symbol)."""
    n = len(active)
    F = ca.SX.sym("F", 6 + 3 * n)
    split = distributed_dynamics(body, active, qz, vz, az, Cz, Cdz, environment, mass, sig, w8, contact, up,
                                 rate_hz, forces=F)
    W = ca.SX.sym("w", split.interface.shape[0])
    touch = W[6 + 4 * n + 6:].T if contact.touch_height is not None else None
    u, f_active, _ = distributed_forces(W[0:6], ca.reshape(W[6:6 + 3 * n], 3, n), W[6 + 3 * n:9 + 3 * n],
                                        W[9 + 3 * n:12 + 3 * n], W[12 + 3 * n:12 + 4 * n].T,
                                        w8.sigma_rf, w8.sigma_rtau, contact, touch)
    return ContactSplit(
        ca.Function("smooth_contact_interface", [qz, vz, az, theta], [ca.cse(split.interface)],
                    ["q", "v", "vdot", "theta"], ["w"]),
        ca.Function("smooth_contact_forces", [W], [ca.cse(ca.vertcat(u, ca.vec(f_active)))], ["w"], ["F"]),
        ca.Function("smooth_contact_residual", [qz, vz, az, theta, F], [ca.cse(split.y)],
                    ["q", "v", "vdot", "theta", "F"], ["y"]))
