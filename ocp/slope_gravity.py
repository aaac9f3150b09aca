"""The ground slope as a variable of a walker's equations of motion, so that one NLP (and
one compiled solver) serves every slope.

A planar walker's slope enters its dynamics only through the gravity vector in the slope
frame, g (-sin gamma, -cos gamma) (``dynamics.walkers.base``; angles, guard, impact and
joint torques are all in the slope frame), and gravity enters the TMT equations linearly,
as the generalized force T(u)^T f_g with f_g = (m_i g_x, m_i g_y, 0) per part and
T = dz/du. So the implicit residual Mbar uddot - F - A^T tau_v of the same walker on a
slope gamma is that of the model (built on its own slope gamma_0) minus
T(u)^T (f_g(gamma) - f_g(gamma_0)). ``gravity_change`` builds that correction as a CasADi
Function of the state and the slope (rad, positive uphill), from the model's own
description (parts, poses, gravity): nothing about a particular walker is assumed.
"""

from __future__ import annotations

import math

import casadi as ca

from dynamics import planar, tmt


def gravity_change(model) -> ca.Function:
    """(x, slope rad) -> T(u)^T (f_g(slope) - f_g(model's slope)) (n_q,): what the
    generalized force of ``model`` (a ``dynamics.walkers.base.PlanarWalker``) gains when
    its ground is tilted to ``slope``; zero at the model's own slope."""
    d = model.description
    n = model.n_q
    u, ud = ca.SX.sym("u", n), ca.SX.sym("udot", n)
    slope = ca.SX.sym("slope")
    z = planar.stack_poses(d.poses(u))
    T = tmt.kinematic_jacobian(z, u)
    gx0, gy0 = (float(v) for v in d.gravity)
    magnitude = math.hypot(gx0, gy0)
    tilted = (-magnitude * ca.sin(slope), -magnitude * ca.cos(slope))
    change = planar.gravity_force(d.parts, tilted) - planar.gravity_force(d.parts, (gx0, gy0))
    return ca.Function("gravity_change", [ca.vertcat(u, ud), slope], [T.T @ change], ["x", "slope"], ["dF"])
