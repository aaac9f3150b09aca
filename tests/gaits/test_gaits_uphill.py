"""The constraint kinds of the step NLP (``ocp.hybrid.build_step_nlp(kinds=...)``), by which
``bench.gaits_uphill`` reads what binds a gait: one kind per constraint row, in order."""

from __future__ import annotations

from ocp.hybrid import build_step_nlp
from problems.gaits.request import GaitRequest
from problems.gaits.step import step_problem


def test_every_constraint_row_has_its_kind():
    request = GaitRequest(model="kneed", knee_sequence="strike-release", method="trapezoidal", nodes=12)
    problem = step_problem(request, request.build_model(), request.intervals)
    kinds: list[str] = []
    nlp = build_step_nlp(problem, kinds)
    assert len(kinds) == nlp.g.shape[0]
    n_points = sum(problem.method.n_points(p.intervals) for p in problem.phases)
    assert kinds.count("swing-foot clearance") == n_points - 2      # every point but the first and the last
    assert kinds.count("periodicity") >= 10 and kinds.count("targets") == 2 and kinds.count("heel strike") == 2
    assert "limit 0 held in phase 0" in kinds and "limit 1 not crossed in phase 0" in kinds
    assert "" not in kinds
