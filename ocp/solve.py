"""NLPs, solver options and immutable solutions; IPOPT with exact Hessians by default."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Mapping

import casadi as ca
import numpy as np

from ocp.layout import Layout

HESSIANS = ("exact", "limited-memory")
LINEAR_SOLVERS = ("mumps",)


@dataclass(frozen=True)
class NLP:
    """min f(w; p) s.t. lbg <= g(w; p) <= ubg, bounds from ``layout``; ``outputs`` are
    named expressions of (w, p) evaluated at the solution."""

    layout: Layout
    w: ca.MX
    parameters: ca.MX
    f: ca.MX
    g: ca.MX
    lbg: np.ndarray
    ubg: np.ndarray
    outputs: Mapping[str, ca.MX]

    @classmethod
    def unconstrained(cls, layout: Layout, w: ca.MX, parameters: ca.MX, f: ca.MX,
                      outputs: Mapping[str, ca.MX] | None = None) -> NLP:
        """min f(w; p) over the bounds of ``layout`` only (no constraints g)."""
        return cls(layout, w, parameters, f, ca.MX(0, 1), np.zeros(0), np.zeros(0), dict(outputs or {}))


@dataclass(frozen=True)
class SolverOptions:
    """IPOPT settings; ``extra`` passes any other IPOPT option through untouched."""

    hessian: str = "exact"
    tol: float = 1e-10
    constraint_tol: float = 1e-10
    max_iter: int = 1000
    print_level: int = 0
    linear_solver: str = "mumps"
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.hessian not in HESSIANS:
            raise ValueError(f"hessian must be one of {HESSIANS}, got {self.hessian!r}")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ValueError(f"linear_solver must be one of {LINEAR_SOLVERS} (HSL is not available and "
                             f"SPRAL crashes with these wheels), got {self.linear_solver!r}")
        if self.max_iter < 1 or self.tol <= 0 or self.constraint_tol <= 0:
            raise ValueError("max_iter must be >= 1 and tolerances positive")

    def ipopt(self) -> dict[str, Any]:
        options = {
            "hessian_approximation": "exact" if self.hessian == "exact" else "limited-memory",
            "tol": self.tol,
            "constr_viol_tol": self.constraint_tol,
            "max_iter": self.max_iter,
            "print_level": self.print_level,
            "linear_solver": self.linear_solver,
            "sb": "yes",
        }
        options.update(self.extra)
        return options


@dataclass(frozen=True)
class Solution:
    """An immutable solve result: values by name, status and statistics, the iterate;
    ``trace`` (k, 2): seconds since the solve started and the objective at each IPOPT
    iteration (empty unless the solver records it)."""

    success: bool
    status: str
    cost: float
    iterations: int
    wall_time: float
    constraint_violation: float
    values: Mapping[str, np.ndarray]
    w: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    trace: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    attempts: tuple[str, ...] = ()
    """One line per solve of a search that ended in this one (its path, status, iterations,
    wall time), in order, when the caller records them (``problems.gaits.strategy.search``)."""

    def __reduce__(self):
        # MappingProxyType does not pickle; the values travel as a dict
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["values"] = dict(self.values)
        return (_solution_from_fields, (fields,))


def _solution_from_fields(fields: dict) -> Solution:
    return Solution(**{**fields, "values": MappingProxyType(fields["values"])})


class Solver:
    """An IPOPT instance for one NLP, reusable across parameter values and guesses.

    ``dense_hessian``: hand IPOPT the exact Hessian of the Lagrangian built at once by
    ``casadi.hessian`` instead of letting ``nlpsol`` derive it. The same matrix; for a
    small, dense problem (a handful of unknowns over a large graph) it takes milliseconds
    to set up where ``nlpsol``'s sparsity-exploiting construction takes about 0.4 s.
    ``record_trace``: keep (seconds since the solve started, objective) at every IPOPT
    iteration in ``Solution.trace``, for time-to-accuracy benchmarks.
    ``expand``: expand the MX graph into scalar SX operations before deriving Jacobians
    and Hessians (casadi ``expand``): a few seconds more to build, about ten times faster
    evaluations (Kneed Walker step, 181 points: Hessian 78 -> 7 ms), worth it for a solver
    reused over many solves. (CasADi JIT with gcc -O1 on the same NLP took 140 s to build
    and evaluated no faster than the expanded graph in the VM, so it is not offered.)
    ``derivatives``: ready-made ``grad_f``/``jac_g``/``hess_lag`` Functions of this NLP
    (``ocp.nlp_derivatives.exact_derivatives``), shared by solvers that differ only in
    their options, so that ``nlpsol`` does not derive them again.
    ``iteration_callback``: an :class:`IterationCallback` IPOPT calls at every iteration
    (e.g. a wall-clock deadline set per solve); not together with ``record_trace``.
    """

    def __init__(self, nlp: NLP, options: SolverOptions = SolverOptions(), dense_hessian: bool = False,
                 record_trace: bool = False, expand: bool = False,
                 derivatives: Mapping[str, ca.Function] | None = None,
                 iteration_callback: IterationCallback | None = None):
        self.nlp = nlp
        self.options = options
        settings = {"ipopt": options.ipopt(), "print_time": False, "error_on_fail": False}
        if expand:
            settings["expand"] = True
        if derivatives:
            settings.update(derivatives)
        if dense_hessian and options.hessian == "exact":
            lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp.g.shape[0])
            lagrangian = lam_f * nlp.f + (ca.dot(lam_g, nlp.g) if nlp.g.shape[0] else 0)
            hessian = ca.triu(ca.hessian(lagrangian, nlp.w)[0])
            settings["hess_lag"] = ca.Function("nlp_hess_l", [nlp.w, nlp.parameters, lam_f, lam_g], [hessian],
                                               ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        self._trace = _IterationTrace(nlp.w.shape[0], nlp.g.shape[0], nlp.parameters.shape[0]) if record_trace else None
        if self._trace is not None:
            settings["iteration_callback"] = self._trace
        if iteration_callback is not None:
            if self._trace is not None:
                raise ValueError("record_trace and iteration_callback cannot be combined")
            settings["iteration_callback"] = iteration_callback
        self._solver = ca.nlpsol("solver", "ipopt", {"x": nlp.w, "p": nlp.parameters, "f": nlp.f, "g": nlp.g},
                                 settings)
        names = list(nlp.outputs)
        self._outputs = ca.Function("outputs", [nlp.w, nlp.parameters], [nlp.outputs[n] for n in names])
        self._output_names = names
        self._violation = ca.Function("g", [nlp.w, nlp.parameters], [nlp.g])

    def solve(self, guess: np.ndarray, parameters: np.ndarray | None = None,
              lam_g: np.ndarray | None = None, lam_x: np.ndarray | None = None) -> Solution:
        nlp = self.nlp
        p = np.zeros(nlp.parameters.shape[0]) if parameters is None else np.asarray(parameters, float)
        lbx, ubx = nlp.layout.bounds()
        arguments = dict(x0=np.clip(guess, lbx, ubx), p=p, lbx=lbx, ubx=ubx, lbg=nlp.lbg, ubg=nlp.ubg)
        if lam_g is not None:
            arguments["lam_g0"] = lam_g
        if lam_x is not None:
            arguments["lam_x0"] = lam_x
        start = time.perf_counter()
        if self._trace is not None:
            self._trace.start(start)
        result = self._solver(**arguments)
        wall = time.perf_counter() - start
        stats = self._solver.stats()
        # IPOPT may return values just outside relaxed bounds; report them on the true bounds
        w = np.clip(np.asarray(result["x"]).ravel(), lbx, ubx)
        g = np.asarray(self._violation(w, p)).ravel()
        violation = float(np.max(np.concatenate([[0.0], nlp.lbg - g, g - nlp.ubg,
                                                  lbx - w, w - ubx])))
        values = dict(nlp.layout.unpack(w))
        for name, value in zip(self._output_names, self._outputs.call([w, p])):
            values[name] = np.asarray(value)
        return Solution(
            success=bool(stats["success"]),
            status=str(stats["return_status"]),
            cost=float(result["f"]),
            iterations=int(stats["iter_count"]),
            wall_time=wall,
            constraint_violation=violation,
            values=MappingProxyType(values),
            w=w,
            lam_g=np.asarray(result["lam_g"]).ravel(),
            lam_x=np.asarray(result["lam_x"]).ravel(),
            trace=np.zeros((0, 2)) if self._trace is None else np.array(self._trace.rows).reshape(-1, 2),
        )


class IterationCallback(ca.Callback):
    """Base of IPOPT per-iteration callbacks (casadi's ``iteration_callback`` option): the
    inputs are nlpsol's outputs at the current iterate (x, f, g, lam_x, lam_g, lam_p), and
    ``eval`` returns ``[1]`` to ask IPOPT to stop or ``[0]`` to go on. A subclass sets its
    own state, calls ``self.construct(name, {})`` last in its ``__init__`` and implements
    ``eval``."""

    def __init__(self, n_x: int, n_g: int, n_p: int):
        ca.Callback.__init__(self)
        self._sizes = {"x": n_x, "f": 1, "g": n_g, "lam_x": n_x, "lam_g": n_g, "lam_p": n_p}

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)


class _IterationTrace(IterationCallback):
    """IPOPT's per-iteration callback: records (seconds since ``start``, objective)."""

    def __init__(self, n_x: int, n_g: int, n_p: int):
        IterationCallback.__init__(self, n_x, n_g, n_p)
        self.rows: list[tuple[float, float]] = []
        self._start = 0.0
        self.construct("iteration_trace", {})

    def start(self, t0: float) -> None:
        self.rows, self._start = [], t0

    def eval(self, arg):
        self.rows.append((time.perf_counter() - self._start, float(arg[1])))
        return [0]
