"""Where the ladder retry stage (``problems.gaits.table_ladder``) skips its bent-contact
continuation (issue 16 items 2 and 3): the rule measured on the committed KW table's
ladders by ``python -m bench.gaits_failures_rules``.

With the 'thesis' knee sequence a strike-release ladder that does not solve its point is
continued in bent-contact (a heel strike on a bent knee) from the farthest point it
reached, its optimum re-cut into the bent-contact phases. On the committed KW table at
55ea73f (118 ladders on 64 rows, 13807 s of IPOPT solves) none of the 45 continuations
solved its point, and only 2 converged any rung, both at downhill points after a
strike-release ladder that had stopped short of its point (3.5 km/h 0.8 m -2.15 deg,
which the touch stage then solved from the continuation's converged graze, and
6.5 km/h 1.0 m -4.3 deg). The continuation is therefore skipped where no continuation
ever converged a single rung:

* ``converged``: the strike-release ladder converged at the point itself (judged failed):
  0 of 17 continuations from such an optimum converged a rung (994 s);
* ``uphill``: slope > 0 deg: 0 of 26 continuations converged a rung (3701 s), and no
  bent-contact gait was solved uphill by any stage (0 of the 185 solved rows).

Skipping them loses no solved point and no graze a later stage solved from (the bench's
replay, column 'continuation rule'). The row's evidence says that the continuation was
not tried and why; ``--continuation always`` runs it everywhere, as before.

A failed rung is halved (``table_ladder.MAX_HALVINGS``) except, in a ladder no
continuation follows (a continuation itself, or where the continuation is skipped), after
a rung that ended ``FINAL_STATUSES`` (:func:`stop_halving`): on the committed KW table at
e826a78 (177 ladders on 97 rows) every failed rung of the 24 solved ladders ended
``Maximum_Iterations_Exceeded``; the 76 rungs that ended Restoration_Phases_Exceeded,
Infeasible_Problem_Detected or at the CPU cap were in ladders that did not solve their
point, and in the 20 ladders with no continuation after them whose later solves the rule
drops (2004 s of 17174, the bench's column 'final-status rule') none converged at the point
either. (Where a continuation follows, a halving past such a rung moves the continuation's
start, from which a later stage solved 3.5 km/h 1.0 m -2.15 deg: kept.) ``always``: every
halving.
"""

from __future__ import annotations

from collections.abc import Mapping

CONTINUATION_CHOICES = ("rule", "always")
"""``rule``: skip the continuation where :func:`skip_continuation` says and halve no rung
where :func:`stop_halving` says; ``always``: never skip, every halving."""
FINAL_STATUSES = ("Restoration_Phases_Exceeded", "Infeasible_Problem_Detected", "Maximum_CpuTime_Exceeded")
"""IPOPT ends of a rung after which no solved ladder on record halved (module docstring)."""


def skip_continuation(point: Mapping[str, float], converged_at_point: bool, mode: str = "rule") -> str | None:
    """Why the bent-contact continuation of a strike-release ladder to ``point`` (km/h, m,
    deg) that did not solve it is skipped, or None when it runs. ``converged_at_point``:
    the strike-release ladder reached the point and IPOPT converged there (the optimum was
    judged not a gait)."""
    if mode not in CONTINUATION_CHOICES:
        raise ValueError(f"continuation mode must be one of {CONTINUATION_CHOICES}, got {mode!r}")
    if mode == "always":
        return None
    if converged_at_point:
        return "the strike-release ladder converged at the point (problems.gaits.table_rules)"
    if point["slope_deg"] > 0:
        return "uphill (problems.gaits.table_rules)"
    return None


def stop_halving(status: str, last_ladder: bool, mode: str = "rule") -> str | None:
    """Why a failed rung that ended with IPOPT ``status`` is not halved, or None when it is
    (module docstring). ``last_ladder``: no continuation follows the ladder."""
    if mode not in CONTINUATION_CHOICES:
        raise ValueError(f"continuation mode must be one of {CONTINUATION_CHOICES}, got {mode!r}")
    if mode == "always" or not last_ladder or status not in FINAL_STATUSES:
        return None
    return f"no halving after {status} where no continuation follows (problems.gaits.table_rules)"
