"""Contact forces eliminated in closed form: the default contact model of the smoothing
energy (``ContactConstants.model == "distributed"``), replacing the spring law (6.2)-(6.7).

Why. The law makes the force of a contact point a function of its height and velocity. A
stance foot is nearly still, so its force is nearly constant and its tangential force
(viscous, -g_tan v_t) nearly zero: it cannot follow a walking stance's loading, double hump
and unloading, nor supply the braking and propulsion forces, which the centre of mass
drives, not the foot. Measured on the CLEAN shared walks at the TRUE ground (kinematic fit
at 6 Hz, 8 sole points; ``python -m problems.smooth.diagnose --clean``): the law at its
best leaves 27 % (OpenSim walk) / 51 % (DeepMimic walk) of body weight as root force,
this model 0.15 % / 1.1 %.

What. At every frame the contact forces f_k (per unit body mass, m/s^2) at the sole points
are unknowns with a Gaussian prior gated by contact: f_k ~ N(0, c_k G) with
G = g_t^2 (I - n n^T) + g_n^2 n n^T (std ``force_normal`` along the ground normal n,
``force_tangential`` along the ground: a soft friction cone) and the contact confidence

    c_k = s(-d_k; zeta_n) exp(-|v_t,k|^2 / slip_speed^2)

(the law's distance gate at height d_k over the plane times a no-slip factor: a point
that carries load rests on the ground; as ``problems.contact.distribution``). The root
wrench the motion needs without contact, r0 (6, per unit mass: force, and torque about
the pelvis origin), becomes r = r0 - sum_k B_k f_k with B_k = [I; [p_k - o]x]. Minimising
E_root = 1/2 r^T S^-1 r (S = diag(sigma_rf^2 I, sigma_rtau^2 I), (6.9)) plus the prior
1/2 sum_k f_k^T (c_k G)^-1 f_k over the forces has the closed form

    f_k = c_k G B_k^T K^-1 r0,   K = S + sum_k c_k B_k G B_k^T   (6 x 6),
    E_root + prior = 1/2 r0^T K^-1 r0 = 1/2 |L^-1 r0|^2,  K = L L^T,

so the energy stays a function of three consecutive poses and theta (the window structure
of :mod:`problems.smooth.hessian` holds). The whitened residual u = L^-1 r0 is returned as
the "root wrench" ``S^(1/2) u`` whose E_root form is the energy's; the physical residual
is r = S K^-1 r0. Not modelled (a smooth closed form cannot): unilateral contact (the
normal force may pull; 13 % / 34 % of the normal force on the clean walks above).
"""

from __future__ import annotations

import casadi as ca

from problems.smooth.weights import ContactConstants


def confidence(heights, tangential_speed2, c: ContactConstants):
    """c_k (1 x N) from heights d (1 x N, m) and squared tangential speeds (1 x N, m^2/s^2)."""
    gate = 0.5 * (1 + ca.tanh(-0.5 * c.zeta_n * heights))
    return gate * ca.exp(-tangential_speed2 / c.slip_speed**2)


def cross_matrix(r):
    """[r]x: the 3 x 3 matrix of r x (casadi SX)."""
    return ca.vertcat(ca.horzcat(0, -r[2], r[1]), ca.horzcat(r[2], 0, -r[0]), ca.horzcat(-r[1], r[0], 0))


def cholesky(K):
    """Lower-triangular L with L L^T = K for a small symmetric positive definite SX K."""
    n = K.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = K[j, j] - sum(L[j][k] ** 2 for k in range(j))
        L[j][j] = ca.sqrt(s)
        for i in range(j + 1, n):
            L[i][j] = (K[i, j] - sum(L[i][k] * L[j][k] for k in range(j))) / L[j][j]
    return L


def forward_substitution(L, b):
    """L^-1 b for the lower-triangular ``L`` of :func:`cholesky` (list of rows)."""
    n = len(L)
    x = []
    for i in range(n):
        x.append((b[i] - sum(L[i][k] * x[k] for k in range(i))) / L[i][i])
    return ca.vertcat(*x)


def back_substitution(L, b):
    """L^-T b for the lower-triangular ``L`` of :func:`cholesky`."""
    n = len(L)
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = (b[i] - sum(L[k][i] * x[k] for k in range(i + 1, n))) / L[i][i]
    return ca.vertcat(*x)


def distributed_forces(r0, points, origin, normal, conf, sigma_rf: float, sigma_rtau: float,
                       c: ContactConstants):
    """(u (6), f (3 x N), residual (6)) of the module docstring: ``r0`` the root wrench per
    unit mass without contact (6), ``points`` the contact points (3 x N, m), ``origin`` the
    pelvis origin (3), ``normal`` the ground normal (3, unit), ``conf`` c_k (1 x N).
    ``u`` is whitened (E_root + prior = |u|^2 / 2), ``f`` per unit mass (m/s^2), the
    residual per unit mass (force m/s^2, torque N m/kg)."""
    n_points = points.shape[1]
    nnT = ca.mtimes(normal, normal.T)
    G = c.force_tangential**2 * (ca.DM.eye(3) - nnT) + c.force_normal**2 * nnT
    S = ca.diag(ca.vertcat(*([sigma_rf**2] * 3 + [sigma_rtau**2] * 3)))
    K = S
    arms = []
    for k in range(n_points):
        X = cross_matrix(points[:, k] - origin)
        arms.append(X)
        B = ca.vertcat(ca.DM.eye(3), X)
        K = K + conf[k] * ca.mtimes([B, G, B.T])
    L = cholesky(K)
    u = forward_substitution(L, r0)
    x = back_substitution(L, u)                                            # K^-1 r0
    forces = []
    for k in range(n_points):
        Bt_x = x[0:3] + ca.mtimes(arms[k].T, x[3:6])
        forces.append(conf[k] * ca.mtimes(G, Bt_x))
    residual = ca.mtimes(S, x)
    return u, ca.horzcat(*forces), residual
