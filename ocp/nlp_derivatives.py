"""Exact first and second derivatives of an NLP, built once and shared by several IPOPT
instances (``ocp.solve.Solver(derivatives=...)``).

``casadi.nlpsol`` derives the objective gradient, the constraint Jacobian and the Hessian
of the Lagrangian itself each time a solver is constructed, and for a gait step NLP
(Kneed Walker, Radau-5 on 54 intervals, about 4 600 unknowns) that takes 9 s of the
10 s a solver costs to build. Solvers of the same NLP that differ only in IPOPT options
(iteration caps, warm-start settings) can share these Functions: a second solver then
builds in about 0.1 s. By default the Functions are derived from the graph expanded to
scalar operations (``casadi.Function.expand``), the same matrices ``nlpsol`` builds with
``expand=True``; the Hessian is the upper triangle of the Hessian of
lam_f f + lam_g^T g in the decision variables, as IPOPT expects.

``expand=False`` derives them on the MX graph itself (its ``map`` nodes stay maps of the
per-point functions' derivatives): the same matrices (to rounding), several times quicker
to build but several times slower to evaluate, so they pay only for a solve of a few
iterations, such as a re-solve from a stored optimum and its multipliers (KW: search
2.4-2.5 s instead of 7.7-8.3 s including the build, ``python -m bench.gaits --fast``).
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

import casadi as ca

from ocp.solve import NLP


def exact_derivatives(nlp: NLP, expand: bool = True) -> Mapping[str, ca.Function]:
    """``{"grad_f", "jac_g", "hess_lag"}`` of ``nlp`` with the input and output names
    ``nlpsol`` expects for its options of the same names; ``expand``: on the scalar
    (SX) graph (slow to build, fast to evaluate) or on the MX graph (module docstring)."""
    if expand:
        expanded = ca.Function("fg", [nlp.w, nlp.parameters], [nlp.f, nlp.g]).expand()
        w = ca.SX.sym("x", nlp.w.shape[0])
        p = ca.SX.sym("p", nlp.parameters.shape[0])
        f, g = expanded(w, p)
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.shape[0])
    else:
        w, p, f, g = nlp.w, nlp.parameters, nlp.f, nlp.g
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    lagrangian = lam_f * f + (ca.dot(lam_g, g) if g.shape[0] else 0)
    return MappingProxyType({
        "grad_f": ca.Function("nlp_grad_f", [w, p], [f, ca.gradient(f, w)], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("nlp_jac_g", [w, p], [g, ca.jacobian(g, w)], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [ca.triu(ca.hessian(lagrangian, w)[0])],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    })
