"""problems.gaits.strategy's solver reuse: one slope-parametric solver serves requests on
other slopes and with other targets, and solves with different wall-time caps share its
NLP and derivatives (the cap is IPOPT's own ``max_wall_time`` on an instance made per
solve); a search's budget is one deadline for all its solves."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ocp.hybrid import build_step_nlp
from ocp.solve import Solver, SolverOptions
from problems.gaits.request import GaitRequest
from problems.gaits.step import initial_guess, step_problem
from problems.gaits import strategy
from problems.gaits.strategy import cached_solver, nlp_parameters, search

AW = GaitRequest(model="anthropomorphic", speed_kmh=4.0, step_length=0.6, method="trapezoidal", nodes=16)


def test_one_solver_for_every_slope_and_cap():
    capped = SolverOptions(extra={"max_wall_time": 30.0})
    _, solver = cached_solver(AW, AW.intervals, SolverOptions())
    downhill = dataclasses.replace(AW, slope_deg=-1.5, speed_kmh=4.5)
    problem, same = cached_solver(downhill, downhill.intervals, capped)
    assert same is solver
    assert problem.model.params.slope == np.radians(-1.5)  # the returned problem is on its own slope
    assert nlp_parameters(downhill).tolist() == [4.5 / 3.6, 0.6, np.radians(-1.5)]
    guess = solver.nlp.layout.pack(initial_guess(AW, AW.build_model(), problem))
    stopped = solver.solve(guess, nlp_parameters(AW), max_wall_time=0.0)
    assert not stopped.success and stopped.status == "Maximum_WallTime_Exceeded"
    assert stopped.iterations <= 1
    solved = solver.solve(guess, nlp_parameters(AW), max_wall_time=30.0)
    assert solved.success, solved.status
    # the same optimum as the NLP built on the request's own slope (no parameter)
    own = step_problem(AW, AW.build_model(), AW.intervals)
    reference = Solver(build_step_nlp(own)).solve(guess, np.array(nlp_parameters(AW)[:2]))
    assert reference.success and abs(reference.cost - solved.cost) < 1e-9
    np.testing.assert_allclose(solved.w, reference.w, atol=1e-6)


def test_warm_start_takes_multipliers_of_the_right_size():
    """From an optimum and its multipliers IPOPT stops at once; multipliers of another NLP
    (wrong sizes) are ignored, not an error. (The AW step is a square feasibility problem,
    so its multipliers save nothing; on the KW table they halve a warm start's iterations,
    see ``problems.gaits.strategy.search``.)"""
    _, _, _, first = search(AW, refinements=0)
    assert first.success, first.status
    _, _, _, again = search(AW, warm=first.w, warm_duals=(first.lam_g, first.lam_x), refinements=0)
    assert again.success and again.iterations <= 2
    np.testing.assert_allclose(again.w, first.w, atol=1e-6)
    _, _, _, other = search(AW, warm=first.w, warm_duals=(first.lam_g[:-1], first.lam_x), refinements=0)
    assert other.success


def test_the_cap_holds_in_the_restoration_phase():
    """IPOPT's restoration phase (forced here from the first iteration) ends at the cap too."""
    resto = SolverOptions(extra={"start_with_resto": "yes"})
    _, solver = cached_solver(AW, AW.intervals, resto)
    problem = step_problem(AW, AW.build_model(), AW.intervals)
    guess = solver.nlp.layout.pack(initial_guess(AW, AW.build_model(), problem))
    stopped = solver.solve(guess, nlp_parameters(AW), max_wall_time=0.0)
    assert not stopped.success and stopped.status == "Maximum_WallTime_Exceeded"
    assert stopped.iterations <= 1
    assert solver.solve(guess, nlp_parameters(AW)).iterations > 10   # uncapped, restoration runs on


def test_a_search_budget_is_one_deadline_for_all_its_solves():
    options = strategy.with_deadline(SolverOptions(extra={"max_wall_time": 5.0}))
    assert strategy.with_deadline(options) is options                 # set once per search
    first = strategy._cap(options)
    assert 4.0 < first <= 5.0
    time.sleep(0.05)
    assert strategy._cap(options) < first                                # what is left, not a fresh 5 s
    spent = dataclasses.replace(options, extra={**options.extra, strategy.DEADLINE: time.perf_counter() - 1.0})
    assert strategy._cap(spent) == 1e-3                                  # past the deadline: stop at once
    _, solver = cached_solver(AW, AW.intervals, SolverOptions())
    assert cached_solver(AW, AW.intervals, spent)[1] is solver           # the deadline is not a solver setting


def test_a_search_lists_every_solve_it_made():
    """``Solution.attempts``: one line per IPOPT solve of the search (its path, the point in
    km/h, m, deg, IPOPT's status, iterations, wall time), so a table row can give each."""
    _, _, _, cold = search(AW, refinements=0)
    assert len(cold.attempts) == 1 and cold.attempts[0].startswith("cold at (4 km/h, 0.6 m, 0 deg) on 16: IPOPT ")
    assert f"{cold.iterations} iterations" in cold.attempts[0]
    _, _, _, warm = search(AW, warm=cold.w, warm_request=AW, refinements=0)
    assert [a.split(":")[0] for a in warm.attempts] == ["warm at (4 km/h, 0.6 m, 0 deg) on 16"]
    assert warm.attempts[0].endswith(f"IPOPT {warm.status}, {warm.iterations} iterations, {warm.wall_time:.1f} s")


def test_a_warm_search_builds_its_solver_before_its_budget_starts(monkeypatch):
    """A budget shorter than the builds of the NLP and its solver still leaves the warm solve
    its whole budget (0800c6f: the KW table's '0 iterations' solves had theirs spent on
    builds under load). Stand-ins make each first build (of an NLP, of a solver) wait
    ``BUILD_WAIT_S`` longer than the budget, as a cache does (later calls do not wait), so
    the check does not depend on the machine's speed or load: a search whose budget covered
    either build would stop at 0 iterations."""
    other = dataclasses.replace(AW, nodes=18)     # a structure not built yet in this process
    guess = search(other, refinements=0)[3]
    assert guess.success, guess.status
    strategy._build_nlp.cache_clear()
    strategy._build_solver.cache_clear()
    waits: list[tuple[str, tuple]] = []

    def first_build_waits(build, name: str):
        def slow(*key):
            if (name, key) not in waits:
                waits.append((name, key))
                time.sleep(BUILD_WAIT_S)
            return build(*key)
        return slow

    monkeypatch.setattr(strategy, "_build_nlp", first_build_waits(strategy._build_nlp, "nlp"))
    monkeypatch.setattr(strategy, "_build_solver", first_build_waits(strategy._build_solver, "solver"))
    start = time.perf_counter()
    _, _, _, warm = search(other, warm=guess.w, warm_duals=(guess.lam_g, guess.lam_x), refinements=0,
                           options=SolverOptions(extra={"max_wall_time": WARM_BUDGET_S}), cold_fallback=False)
    assert {name for name, _ in waits} == {"nlp", "solver"}             # both were built ...
    assert time.perf_counter() - start > 2 * BUILD_WAIT_S > WARM_BUDGET_S   # ... outlasting the budget
    assert warm.success and warm.iterations >= 1, (warm.status, warm.iterations)   # yet the solve ran
    np.testing.assert_allclose(warm.w, guess.w, atol=1e-6)


BUILD_WAIT_S = 1.5
"""The stand-in builds' extra wait (s), longer than ``WARM_BUDGET_S``."""
WARM_BUDGET_S = 1.0
"""The warm search's budget (s): ample for a warm solve from the optimum (2 iterations,
a few ms), less than either stand-in build."""
