"""Knee sequences the single-gait CLI need not rerun at a point of a committed gait table:
those whose table optimum there costs more than ``DOMINATED_RATIO`` times another
candidate's table optimum at the same point on the same mesh (``--knee-sequence auto``
keeps the cheapest solved gait, so such a rerun cannot win unless its optimum moves by
that factor). They are deferred, not dropped: the CLI runs them when no gait of its own
run is cheaper than their table cost over ``DOMINATED_RATIO`` (e.g. the rival fails).

Why: at the main command's point (5 km/h, 0.7 m, +4.3 deg) the KW table holds
strike-release at cost 0.4066 (on 122 intervals, refined from 54) and the free-family
table free at 0.0609; the CLI's strike-release rerun took 16-19 s of a 21.4 s command
(``results/bench/gaits_main_command.txt`` at b3d3a75) and reached 0.398 on its own mesh,
6.5 times the free gait it lost to. Costs are the step NLP's (thesis (4.9), per kg and
metre; dimensionless as stored in the tables' ``candidates`` column)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from problems.gaits.request import GaitRequest
from problems.gaits.stored import candidates_at

DOMINATED_RATIO = 1.5
"""Factor by which a knee sequence's table optimum must exceed another candidate's at the
same point to be deferred. A warm rerun from a table optimum moves its cost by a few per
cent (strike-release at the main command's point: 0.4066 -> 0.398 on the CLI's mesh,
2 %), so a factor 1.5 leaves a wide margin."""


def table_costs(table: Path, request: GaitRequest) -> dict[str, float]:
    """Knee sequence -> cost of its solved verdict (passed the judge) in ``table``'s row at
    exactly ``request``'s point, computed on the request's method and intervals (the
    row's ``candidates`` column, ``NAME:VERDICT:COST`` entries); empty elsewhere."""
    return {parts[0]: float(parts[2]) for parts in candidates_at(table, request)
            if len(parts) == 3 and parts[1] == "solved"}


def dominated(tables: Sequence[Path], request: GaitRequest, sequences: Sequence[str],
              ratio: float = DOMINATED_RATIO) -> dict[str, tuple[float, str]]:
    """Of ``sequences`` (the candidates of an ``auto`` request), those to defer: sequence ->
    (its cheapest table cost at the point, why, in words). Empty for a preference-ordered
    setting (``thesis``: the first solved wins, cost does not decide) or where fewer than
    two candidates have a table optimum at the point."""
    if request.walker.first_solved_wins(request.knee_sequence):
        return {}
    best: dict[str, tuple[float, Path]] = {}
    for table in tables:
        for name, cost in table_costs(table, request).items():
            if name in sequences and (name not in best or cost < best[name][0]):
                best[name] = (cost, table)
    deferred = {}
    for name, (cost, table) in best.items():
        rivals = [(c, n, t) for n, (c, t) in best.items() if n != name and c * ratio < cost]
        if rivals:
            c, n, t = min(rivals)
            deferred[name] = (cost, f"its optimum at this point in {table} costs {cost:.4g}, above {ratio:g} x "
                                    f"{n}'s {c:.4g} in {t}; rerun only if no gait cheaper than {cost / ratio:.4g} "
                                    "is solved")
    return deferred
