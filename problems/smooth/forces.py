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

    c_k = s(-d_k; gate_zeta) exp(-|v_t,k|^2 / slip_speed^2)

(a distance gate at height d_k over the plane, steeper than the law's, times a no-slip factor: a point
that carries load rests on the ground; as ``problems.contact.distribution``). The root
wrench the motion needs without contact, r0 (6, per unit mass: force, and torque about
the pelvis origin), becomes r = r0 - sum_k B_k f_k with B_k = [I; [p_k - o]x]. Minimising
E_root = 1/2 r^T S^-1 r (S = diag(sigma_rf^2 I, sigma_rtau^2 I), (6.9)) plus the prior
1/2 sum_k f_k^T (c_k G)^-1 f_k over the forces has the closed form

    f_k = c_k G B_k^T K^-1 r0,   K = S + sum_k c_k B_k G B_k^T   (6 x 6),
    E_root + prior = 1/2 r0^T K^-1 r0 = 1/2 |L^-1 r0|^2,  K = L L^T,

so the energy stays a function of three consecutive poses and theta (the window structure
of :mod:`problems.smooth.hessian` holds).

Unilateral contact (the default, ``ContactConstants.push_passes`` > 0). That Gaussian
closed form lets normal forces pull (4.5 % of the normal force on the clean OpenSim walk,
33 % on the clean DeepMimic walk). So a few more closed-form passes follow, each around the
previous forces projected into the friction cone without pull (softplus of the normal
force, tangential part at most a_tan times it) with a narrow prior: a smooth stand-in for
the active-set steps of non-negative least squares. The forces returned are the last
pass's, projected once more and scaled by the best non-negative factor (a line search along
them, so never worse than no contact): they never pull and stay in the friction cone BY
CONSTRUCTION, and E_root is that of the physical residual they leave, r = r0 - sum B_k f_k
(u = S^(-1/2) r, no prior term). Clean clips at their true ground
(``python -m problems.smooth.diagnose --clean``): OpenSim walk 1.21 % BW left (non-negative
least squares: 1.76 %), DeepMimic walk 17.7 % (NNLS 16 %: its kinematics at the body's sole
points is not unilaterally consistent). With ``push_passes`` = 0 the Gaussian model is
returned, its whitened residual u = L^-1 r0 and physical residual r = S K^-1 r0.

Touch (``ContactConstants.touch_height``, the energy's default 2 cm). The best factor
makes up for any uniform loss of force, so a stance foot 2-5 cm above the plane still
carried the body, and E_p (6.12), which costs a_d exp(-b d) per point, lowered the plane
under the feet for free (corrupted 1 s DeepMimic walk, one 30 Hz stage: the stance sole
14-63 mm over the plane, the plane 12 cm under the true ground). So the energy multiplies
each point's final force, after the scaling, by touch_k = s(-(d_k - touch_height);
touch_zeta) (0.95 at 1 cm, 1/2 at 2 cm, 0.05 at 3 cm): only points near the ground carry
load, and E_root holds the stance feet there, as the thesis's law does with its force
kn (1/2 - d). A point that touches is not affected; with touch the forces are no longer
guaranteed never worse than no contact. Measured (one-off runs; gate_zeta 300 in all):

* clean OpenSim walk, its 3 Hz fit at the TRUE ground (the smoother's start; as
  ``python -m problems.smooth.diagnose --clean``), RMS root force left: no touch 3.75 % of
  body weight, touch 1 cm 24.0 % (the lowest sole point is on the ground, median 1.8 mm,
  but heel or toe points sit 1-3 cm up and their force is needed), 2 cm 4.45 %, 3 cm
  3.76 % (gate_zeta 100: no touch 1.21 %, 2 cm 7.77 %, 3 cm 2.32 %);
* first second of the DeepMimic walk with 1.5 cm white noise, one 30 Hz stage, 80
  iterations (ankle-pronation sigma_dtau 0.10-0.16): float of the soles over the estimated
  plane 7.9 mm without touch, 0.22 mm at 1 cm, 1.3 mm at 2 cm (gate 100 + 3 cm: 6.0 mm);
  penetration 0.04 / 1.5 / 0.20 mm; MPJPE 14.5 / 15.5 / 15.0 mm; tilt 1.30 / 1.17 / 1.91
  deg; without touch the stage converged (43 iterations), with it IPOPT's objective test
  stops it with 2.3-2.7 (about 2e-3 of the energy) still promised;
* the corpus clip deepmimic_walk-global cut to 1 s, one 30 Hz stage, 60 iterations: float
  41.7 mm without touch, 12.5 at 1 cm, 17.6 at 2 cm (gate 100 + 3 cm: 31.9); plane offset
  error -123 / -78 / -96 mm, tilt 3.6 / 2.3 / 2.8 deg, MPJPE 48.5 / 46.2 / 48.1 mm.
"""

from __future__ import annotations

import casadi as ca

from problems.smooth.weights import ContactConstants


def confidence(heights, tangential_speed2, c: ContactConstants):
    """c_k (1 x N) from heights d (1 x N, m) and squared tangential speeds (1 x N, m^2/s^2)."""
    gate = 0.5 * (1 + ca.tanh(-0.5 * c.gate_zeta * heights))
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


def _solve(r0, arms, normal, conf, G, S, means=None):
    """(u, K^-1 (r0 - sum B_k mu_k), per-point forces (list of N 3-vectors)) of one
    closed-form pass: confidences ``conf`` (N scalars), the per-point prior covariance
    shape ``G`` (3 x 3, (m/s^2)^2) and prior means ``means`` (N 3-vectors, m/s^2; None: 0)."""
    K = S
    b = r0
    for k, X in enumerate(arms):
        B = ca.vertcat(ca.DM.eye(3), X)
        K = K + conf[k] * ca.mtimes([B, G, B.T])
        if means is not None:
            b = b - ca.mtimes(B, means[k])
    L = cholesky(K)
    u = forward_substitution(L, b)
    x = back_substitution(L, u)
    forces = [conf[k] * ca.mtimes(G, x[0:3] + ca.mtimes(arms[k].T, x[3:6])) for k in range(len(arms))]
    if means is not None:
        forces = [means[k] + f for k, f in enumerate(forces)]
    return u, x, forces


def unilateral(f, normal, c: ContactConstants):
    """The force ``f`` (3, m/s^2) of a point projected smoothly into its friction cone:
    normal part softplus(n . f) (never pulling), tangential part scaled to at most
    ``c.a_tan`` times it (|t| a / sqrt(|t|^2 + a^2), a = a_tan softplus)."""
    fn = ca.dot(normal, f)
    t = f - normal * fn
    push = _softplus(fn, c.push_scale)
    cap = c.a_tan * push
    return normal * push + t * (cap / ca.sqrt(ca.sumsqr(t) + cap**2))


def distributed_forces(r0, points, origin, normal, conf, sigma_rf: float, sigma_rtau: float,
                       c: ContactConstants, touch=None):
    """(u (6), f (3 x N), residual (6)) of the module docstring: ``r0`` the root wrench per
    unit mass without contact (6), ``points`` the contact points (3 x N, m), ``origin`` the
    pelvis origin (3), ``normal`` the ground normal (3, unit), ``conf`` c_k (1 x N).
    ``u`` is whitened (``push_passes`` 0: E_root + prior = |u|^2 / 2; else E_root =
    |u|^2 / 2), ``f`` per unit mass (m/s^2), the residual per unit mass (force m/s^2,
    torque N m/kg). ``touch`` (1 x N, in [0, 1], or None): with ``push_passes`` > 0, each
    point's final force times it, after the best-factor scaling (module docstring).

    Unilateral contact and friction (``c.push_passes`` > 0): each further pass repeats the
    closed form with every point's prior mean at the previous pass's force projected into
    its friction cone (:func:`unilateral`: never pulling, tangential at most a_tan times
    normal; times c_k^2 / (c_k^2 + 10^-4), so that points off the ground carry none) and a
    narrow prior (std ``c.push_std`` per component) around it, a smooth stand-in for the
    active-set steps of non-negative least squares. The forces returned are the last
    pass's, projected once more and scaled by the best non-negative factor (never worse
    than no contact): they never pull and stay in the friction cone BY CONSTRUCTION, and the residual is the physical one they leave, r = r0 - sum_k B_k f_k,
    with u = S^(-1/2) r (E_root = |u|^2 / 2 of (6.9), no prior term): what pushing forces
    cannot supply is root force, as a unilateral contact must leave it."""
    n_points = points.shape[1]
    S = ca.diag(ca.vertcat(*([sigma_rf**2] * 3 + [sigma_rtau**2] * 3)))
    arms = [cross_matrix(points[:, k] - origin) for k in range(n_points)]
    nnT = ca.mtimes(normal, normal.T)
    G = c.force_tangential**2 * (ca.DM.eye(3) - nnT) + c.force_normal**2 * nnT
    weights = [conf[k] for k in range(n_points)]
    u, x, forces = _solve(r0, arms, normal, weights, G, S)
    if c.push_passes == 0:
        return u, ca.horzcat(*forces), ca.mtimes(S, x)
    on = [w**2 / (w**2 + 1e-4) for w in weights]
    for _ in range(c.push_passes):
        means = [on[k] * unilateral(f, normal, c) for k, f in enumerate(forces)]
        u, x, forces = _solve(r0, arms, normal, weights, c.push_std**2 * ca.DM.eye(3), S, means)
    forces = [on[k] * unilateral(f, normal, c) for k, f in enumerate(forces)]
    supplied = ca.SX.zeros(6)
    for k, X in enumerate(arms):
        supplied = supplied + ca.vertcat(forces[k], ca.mtimes(X, forces[k]))
    # the best non-negative multiple of these forces (a line search along them, never worse
    # than no contact): alpha = max(0, <Bf, r0>_S / <Bf, Bf>_S), smoothly
    scale = 1.0 / ca.vertcat(*([sigma_rf] * 3 + [sigma_rtau] * 3))
    wb, wr = supplied * scale, r0 * scale
    alpha = _softplus(ca.dot(wb, wr) / (ca.dot(wb, wb) + 1e-9), 0.001) - 1e-5
    forces = [alpha * f for f in forces]
    if touch is not None:
        # after the scaling, so that it cannot make up for the force a point off the ground loses
        forces = [touch[k] * f for k, f in enumerate(forces)]
        supplied = ca.SX.zeros(6)
        for k, X in enumerate(arms):
            supplied = supplied + ca.vertcat(forces[k], ca.mtimes(X, forces[k]))
    else:
        supplied = alpha * supplied
    residual = r0 - supplied
    u = residual * scale
    return u, ca.horzcat(*forces), residual


def _softplus(x, scale: float):
    """scale log(1 + exp(x / scale)) in its overflow-free form: a smooth max(x, 0) (same
    unit as x), plus a floor of 1 % of ``scale`` so that a tangential std never reaches zero
    (K stays well conditioned)."""
    return ca.fmax(x, 0) + scale * ca.log1p(ca.exp(-ca.fabs(x) / scale)) + 0.01 * scale
