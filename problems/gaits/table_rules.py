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
"""

from __future__ import annotations

from collections.abc import Mapping

CONTINUATION_CHOICES = ("rule", "always")
"""``rule``: skip the continuation where :func:`skip_continuation` says; ``always``: never skip."""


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
