"""The TMT method (thesis §2.2.2-2.2.3) as one generic, model-agnostic implementation.

A mechanical system is described by
  * generalized coordinates ``u`` and velocities ``udot`` (CasADi SX/MX column vectors),
  * a kinematic map ``z(u)`` to the poses of its unconstrained parts (positions and
    orientations stacked, thesis (2.33)),
  * the mass matrix ``M`` of those parts in z-space (constant for planar bodies, pose
    dependent for quaternion bodies, (2.34)),
  * the z-space forces ``f`` acting on the parts (gravity, springs, applied loads, and for
    quaternion bodies the Coriolis term a(z, zdot) of (2.38)).

From these the TMT method gives (2.32)

    Mbar(u) uddot = T^T f + g,   T = dz/du,  Mbar = T^T M T,  g = -T^T M (dT/dt) udot,

extra holonomic constraints e(u) = 0 enter with Lagrange multipliers as in (2.40), impacts
follow from momentum balance over an impulsive event, and unilateral joint limits
a_j^T u >= b_j are handled as in thesis (4.6)-(4.8).

All functions are pure and symbolic: they build CasADi expressions and never evaluate.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

Symbolic = ca.SX | ca.MX


@dataclass(frozen=True)
class TMTEquations:
    """Equations of motion ``mass_matrix @ uddot = force`` in generalized coordinates."""

    mass_matrix: Symbolic
    force: Symbolic


def kinematic_jacobian(z: Symbolic, u: Symbolic) -> Symbolic:
    """T = dz/du, the map from generalized velocities to part velocities (2.28)."""
    return ca.jacobian(z, u)


def convective_acceleration(z: Symbolic, u: Symbolic, udot: Symbolic) -> Symbolic:
    """(dT/dt) udot: the part accelerations when uddot = 0 (the second term of (2.29))."""
    zdot = ca.jtimes(z, u, udot)
    return ca.jtimes(zdot, u, udot)


def equations_of_motion(
    z: Symbolic, u: Symbolic, udot: Symbolic, mass: Symbolic, force: Symbolic
) -> TMTEquations:
    """Unconstrained TMT equations (2.32).

    Args:
        z: kinematic map z(u), shape (nz, 1).
        u, udot: generalized coordinates and velocities, shape (nu, 1).
        mass: z-space mass matrix M, shape (nz, nz); may depend on u.
        force: z-space force f(u, udot), shape (nz, 1).
    """
    T = kinematic_jacobian(z, u)
    mass_matrix = T.T @ mass @ T
    convective = -T.T @ (mass @ convective_acceleration(z, u, udot))
    return TMTEquations(mass_matrix, T.T @ force + convective)


def constrained_accelerations(
    eom: TMTEquations, constraint: Symbolic, u: Symbolic, udot: Symbolic
) -> tuple[Symbolic, Symbolic]:
    """Accelerations and multipliers under extra constraints e(u) = 0, thesis (2.40).

    Solves [[Mbar, E^T], [E, 0]] [uddot; lambda] = [rhs; -(dE/du udot) udot] with
    E = de/du. The multiplier is the generalized constraint force ``E^T lambda`` added to
    the right-hand side.

    Returns:
        (uddot, lambda)
    """
    E = ca.jacobian(constraint, u)
    edot = E @ udot
    n_u, n_e = u.shape[0], constraint.shape[0]
    kkt = ca.blockcat([[eom.mass_matrix, E.T], [E, ca.DM.zeros(n_e, n_e)]])
    rhs = ca.vertcat(eom.force, -ca.jtimes(edot, u, udot))
    solution = ca.solve(kkt, rhs)
    return solution[:n_u], solution[n_u:]


def impact_velocities(
    jacobian_before: Symbolic,
    jacobian_after: Symbolic,
    mass: Symbolic,
    udot_before: Symbolic,
    impulse: Symbolic,
) -> Symbolic:
    """Post-impact generalized velocities from z-space momentum balance, thesis (3.7)/(4.5).

    Over an impulsive event the part momenta change by the applied impulse ``impulse``
    (z-space, e.g. a toe-off push) plus constraint impulses that do no work on the
    admissible post-impact velocities ``T_after udot_after``. Projecting the momentum
    balance M (T_after udot_after - T_before udot_before) = impulse + constraint impulses
    onto the post-impact admissible directions removes the unknown constraint impulses:

        T_after^T M T_after udot_after = T_after^T (M T_before udot_before + impulse).

    Both Jacobians must map into the same z-space (the same parts in the same order).
    """
    m_after = jacobian_after.T @ mass @ jacobian_after
    momentum = jacobian_after.T @ (mass @ (jacobian_before @ udot_before) + impulse)
    return ca.solve(m_after, momentum)


def remove_velocity_into_limits(
    mass_matrix: Symbolic, limit_rows: Symbolic, active: Symbolic, udot: Symbolic
) -> Symbolic:
    """Impulsive stop at joint limits a_j^T u >= b_j, thesis (4.6).

    Solves [[Mbar, -A], [A^T, 0]] [udot_plus; lambda] = [Mbar udot; 0] for the limits
    flagged in ``active`` (0/1 per row of ``limit_rows``): the generalized momentum
    changes only along the limit normals, and the velocity into each flagged limit
    becomes zero. Unflagged limits get lambda = 0, which keeps the system regular.

    Args:
        mass_matrix: Mbar(u), (nu, nu).
        limit_rows: the a_j^T as rows, (nl, nu).
        active: 0/1 flags, (nl, 1).
        udot: velocity before the stop, (nu, 1).
    """
    rows = _masked_limit_rows(limit_rows, active)
    solution = _limit_kkt_solve(mass_matrix, limit_rows, rows, active, mass_matrix @ udot)
    return solution[: udot.shape[0]]


def limit_constrained_accelerations(
    mass_matrix: Symbolic, force: Symbolic, limit_rows: Symbolic, active: Symbolic
) -> tuple[Symbolic, Symbolic]:
    """Accelerations with the active joint limits held, thesis (4.8).

    Adds the virtual torques A tau_v along the active limit normals so that
    a_j^T uddot = 0 for each active limit j: [[Mbar, -A], [A^T, 0]] [uddot; tau_v] = [F; 0].
    For inactive limits tau_v = 0. A limit should stay active only while tau_v >= 0
    (the limit can only push).

    Returns:
        (uddot, tau_v)
    """
    rows = _masked_limit_rows(limit_rows, active)
    solution = _limit_kkt_solve(mass_matrix, limit_rows, rows, active, force)
    n_u = force.shape[0]
    return solution[:n_u], solution[n_u:]


def _masked_limit_rows(limit_rows: Symbolic, active: Symbolic) -> Symbolic:
    return ca.diag(active) @ limit_rows


def _limit_kkt_solve(mass_matrix, limit_rows, masked_rows, active, top_rhs):
    """Solve the (4.6)/(4.8) saddle-point system with inactive rows replaced by tau_v = 0."""
    n_l = limit_rows.shape[0]
    inactive = ca.diag(1 - active)
    kkt = ca.blockcat([[mass_matrix, -limit_rows.T @ ca.diag(active)], [masked_rows, inactive]])
    rhs = ca.vertcat(top_rhs, ca.DM.zeros(n_l, 1))
    return ca.solve(kkt, rhs)
