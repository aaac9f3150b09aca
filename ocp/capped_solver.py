"""An IPOPT solver of one NLP whose wall-time cap and early stop are set per solve (shared
NLP and derivatives, one IPOPT instance per capped solve), used by the gait searches
(``problems.gaits.strategy``) and their benchmarks."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ocp.restoration import RestorationWatch
from ocp.solve import NLP, Solution, Solver, SolverOptions


class CappedSolver:
    """A cached solver of a slope-parametric step NLP whose wall-time cap and early stop
    are set per solve. The IPOPT option ``max_wall_time`` in the options a search is given
    is taken out of the cached solver's options (so solves with different caps share its
    NLP and derivatives) and set on an IPOPT instance made for the solve from them (~0.1 s
    with the shared derivatives; the uncapped instance is kept). IPOPT checks it once per
    iteration, so a solve can overrun it by its last iteration: late iterations of a
    failing solve are slow (MUMPS reallocating its workspace: one iteration of 188 s,
    ``bench.gaits_failures``). Every instance carries an ``ocp.restoration.RestorationWatch``
    that also stops the solve at the cap's deadline (restoration iterations included)
    and, if asked (``max_restorations``), at its n-th restoration-phase entry."""

    def __init__(self, nlp: NLP, derivatives, options: SolverOptions):
        self.nlp, self._derivatives, self._options = nlp, derivatives, options
        self._uncapped: tuple[Solver, RestorationWatch] | None = None

    def instance(self, max_wall_time: float = math.inf) -> tuple[Solver, RestorationWatch]:
        """The IPOPT instance for a solve capped at ``max_wall_time`` s, and its watch."""
        if not math.isfinite(max_wall_time) and self._uncapped is not None:
            return self._uncapped
        watch = RestorationWatch(self.nlp.w.shape[0], self.nlp.g.shape[0], self.nlp.parameters.shape[0])
        if not math.isfinite(max_wall_time):
            self._uncapped = Solver(self.nlp, self._options, derivatives=self._derivatives,
                                    iteration_callback=watch), watch
            return self._uncapped
        capped = dataclasses.replace(self._options, extra={**self._options.extra,
                                                           "max_wall_time": max(float(max_wall_time), 1e-6)})
        return Solver(self.nlp, capped, derivatives=self._derivatives, iteration_callback=watch), watch

    def solve(self, guess: np.ndarray, parameters: np.ndarray, max_wall_time: float = math.inf,
              duals: tuple[np.ndarray, np.ndarray] | None = None, max_restorations: int | None = None) -> Solution:
        """One IPOPT solve from ``guess`` (and the multipliers ``duals`` = (lam_g, lam_x) of
        a neighbouring optimum of this NLP, if given and of the right sizes), stopped after
        ``max_wall_time`` s (status ``Maximum_WallTime_Exceeded``) or, with
        ``max_restorations``, at that restoration-phase entry (``Restoration_Phases_Exceeded``)."""
        lam_g = lam_x = None
        if duals is not None and duals[0].shape == (self.nlp.g.shape[0],) and duals[1].shape == guess.shape:
            lam_g, lam_x = duals
        solver, watch = self.instance(max_wall_time)
        deadline = time.perf_counter() + max_wall_time if math.isfinite(max_wall_time) else math.inf
        watch.arm(max_restorations, deadline)
        solution = solver.solve(guess, parameters, lam_g=lam_g, lam_x=lam_x)
        if watch.stop_status is not None and solution.status == "User_Requested_Stop":
            solution = dataclasses.replace(solution, status=watch.stop_status)
        return solution
