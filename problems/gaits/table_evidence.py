"""What a gait-table row says about each candidate knee sequence of its point: the
``candidates`` cell (sequence:status:cost) and the ``evidence`` cell (the start each got
and what it gave, speeds in km/h), used by :mod:`problems.gaits.table_points`."""

from __future__ import annotations

from ocp.solve import Solution
from problems.gaits.judge import Gait
from problems.gaits.request import GaitRequest


def _judged(result: Gait | Solution) -> bool:
    """A judged verdict (it has the solution it judged) rather than a bare IPOPT solution
    (by attribute, so that the stand-in verdicts of the table tests count too)."""
    return hasattr(result, "solution")


def touched(gait: Gait) -> bool:
    """Whether ``gait`` is a touch retry's (a phase of its problem starts on a touched limit)."""
    problem = getattr(gait, "problem", None)       # (stand-in verdicts of the scheduler tests have none)
    return problem is not None and any(any(phase.touched) for phase in problem.phases)


def candidate_text(candidate: GaitRequest, result: Gait | Solution | None) -> str:
    """One entry of the row's ``candidates`` cell: 'SEQUENCE:STATUS:COST' (a touch retry's
    winner 'SEQUENCE+touch'), 'SEQUENCE:not-tried' or 'SEQUENCE:not-judged:COST'."""
    if result is None:
        return f"{candidate.knee_sequence}:not-tried"
    if _judged(result):
        name = candidate.knee_sequence + ("+touch" if touched(result) else "")
        return f"{name}:{result.status}:{result.solution.cost:.6g}"
    return f"{candidate.knee_sequence}:not-judged:{result.cost:.6g}"


def evidence_text(candidate: GaitRequest, result: Gait | Solution | None, start: str) -> str:
    """What one candidate was given and what it gave, for the row's ``evidence`` column
    (speeds in km/h, the CLI's unit)."""
    if result is None:
        return f"{candidate.knee_sequence} {start}"
    if _judged(result):
        verdict = result.status if result.status == "solved" else f"{result.status} ({result.reason})"
        if touched(result):
            verdict += " by the touch retry"
        return (f"{candidate.knee_sequence} {start}: {verdict}, cost {result.solution.cost:.4g}, "
                f"{result.solution.iterations} iterations, IPOPT {result.solution.status}")
    return (f"{candidate.knee_sequence} {start}: IPOPT {result.status}, cost {result.cost:.4g}, "
            f"not judged (a cheaper sequence was solved)")
