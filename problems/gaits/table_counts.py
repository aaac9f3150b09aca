"""Counts of a gait table's rows for the ladder retry stage's ``--summary``
(``problems.gaits.table_ladder``): solved rows per slope, and the stage's own rows."""

from __future__ import annotations

import statistics
from collections.abc import Mapping, Sequence

from problems.gaits.table_touch import POINT_METHOD

LADDER_METHOD = "ladder"
"""``point_method`` of a row the ladder stage computed starts with this and a space."""


def counts(rows: Sequence[Mapping[str, str]]) -> str:
    """Counts of a table's rows: solved per slope (deg), and the ladder stage's rows (the
    last attempt's ``point_method`` is a ladder's): how many, solved, and their whole-search
    wall times ``seconds`` (median, sum; s) solved and failed."""
    by_slope: dict[float, int] = {}
    for r in rows:
        by_slope.setdefault(float(r["slope_deg"]), 0)
        by_slope[float(r["slope_deg"])] += r["status"] == "solved"
    solved = sum(by_slope.values())
    lines = [f"{solved} of {len(rows)} solved ({100 * solved / len(rows):.0f} %); by slope "
             + "/".join(f"{k:g}" for k in sorted(by_slope)) + ": " + "/".join(str(by_slope[k]) for k in sorted(by_slope))]
    ladder = [r for r in rows if r.get(POINT_METHOD, "").startswith(LADDER_METHOD + " ")]
    for status in ("solved", "failed"):
        times = sorted(float(r["seconds"]) for r in ladder if (r["status"] == "solved") == (status == "solved"))
        median = f"median {statistics.median(times):.1f} s, " if times else ""
        lines.append(f"ladder stage rows {status}: {len(times)}, {median}sum {sum(times):.0f} s")
    ladders = sum(r.get("evidence", "").count("ladder retry stage from (") for r in ladder)
    return "\n".join(lines + [f"ladders run on these rows (attempts): {ladders}"])
