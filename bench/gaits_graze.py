"""How close the committed gait table's solved optima come to a heel strike at the legs'
passing (issue 16 items 1, 2: why a converged optimum "re-simulates to a step of ~1e-14 m").

For every solved row of a table whose stored optimum is on its own mesh (no solve): the
transcription's lowest interior swing-foot point (``model.heel_strike``'s height, m, at
every collocation point but the first and last) and, at that point, the swing foot's
lead over the stance foot (the guard's arming distance, m: positive ahead), and where in
the step it is (fraction of the step's points). The exact simulator (``ocp.stride``)
stops a step at a ground crossing of an armed swing foot: an optimum whose swing foot
grazes the ground (height ~0) with a lead of ~0 passes the judge or ends its exact step
there (step ~0, the "scuff" failure) by the sign of a lead of that size, i.e. by
round-off and solver tolerance rather than by the gait.

``python -m bench.gaits_graze [--table DIR]`` writes results/bench/gaits_graze.json and .md.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from typing import Sequence

import numpy as np

from ocp.hybrid import step_layout
from problems.common.atomic import atomic_path
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, stored_iterate, table_config

GROUND_M = 1e-8
"""A swing-foot point this close to the ground (m) is on it (IPOPT's constraint tolerance scale)."""
LEADS_M = (1e-6, 1e-4, 1e-2)
"""Lead thresholds (m) of the report's counts."""


def lowest_point(request, w: np.ndarray) -> dict[str, float] | None:
    """The lowest interior swing-foot point of the optimum ``w`` of ``request``'s NLP:
    height (m), lead over the stance foot (m), fraction of the step; None when ``w`` is of
    another mesh."""
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    layout = step_layout(problem)
    if w.size != layout.size:
        return None
    values = layout.unpack(w)
    X = np.vstack([values[f"X{i}"] for i in range(len(problem.phases))])[1:-1]
    height, lead = (np.asarray(v).ravel() for v in model.heel_strike.map(X.shape[0])(X.T))
    k = int(np.argmin(height))
    return dict(height_m=float(height[k]), lead_m=float(lead[k]), step_fraction=(k + 1) / (X.shape[0] + 1))


def survey(table_dir: Path) -> list[dict]:
    """``lowest_point`` of every solved row of ``table_dir``'s table with a usable payload."""
    csv_path = table_dir / "table.csv"
    table = read_table(csv_path)
    rows = []
    for k in range(len(table["status"])):
        if table["status"][k] != "solved":
            continue
        found = stored_iterate(table_dir / "table.warm", table, k, table_config(table, "kneed", k))
        low = None if found is None else lowest_point(*found)
        if low is not None:
            rows.append(dict(point=[float(table[a][k]) for a in ("speed_kmh", "step_length_m", "slope_deg")],
                             knee_sequence=str(table["knee_sequence"][k]), **low))
    return rows


def counts(rows: list[dict]) -> dict[str, int]:
    """How many rows graze: on the ground, and within each ``LEADS_M`` of the stance foot
    (all, and ahead of it)."""
    on = [r for r in rows if abs(r["height_m"]) <= GROUND_M]
    out = {"rows": len(rows), "on_ground": len(on)}
    for lead in LEADS_M:
        near = [r for r in on if abs(r["lead_m"]) <= lead]
        out[f"within_{lead:g}"] = len(near)
        out[f"within_{lead:g}_ahead"] = sum(r["lead_m"] > 0 for r in near)
    return out


def markdown(rows: list[dict], table_dir: str) -> str:
    """The report: counts over all rows, per slope and knee sequence, and the near rows' leads."""
    head = ["rows", "on_ground"] + [f"within_{lead:g}{s}" for lead in LEADS_M for s in ("", "_ahead")]
    lines = ["# Solved gaits whose swing foot grazes the ground at the legs' passing", "",
             f"`python -m bench.gaits_graze --table {table_dir}` (see its docstring; stored optima, no solve). Per solved "
             f"row the transcription's lowest interior swing-foot point: on the ground = height within {GROUND_M:g} m; "
             "within L = its lead over the stance foot |lead| <= L m (ahead: lead > 0, the simulator's guard armed).", "",
             "| group | " + " | ".join(h.replace("_", " ") for h in head) + " |", "|---" * (len(head) + 1) + "|"]
    groups = collections.defaultdict(list)
    for r in rows:
        groups[f"{r['point'][2]:+g} deg"].append(r)
        groups[r["knee_sequence"]].append(r)
    for name, part in [("all", rows)] + sorted(groups.items()):
        c = counts(part)
        lines.append(f"| {name} | " + " | ".join(str(c[h]) for h in head) + " |")
    on = [r for r in rows if abs(r["height_m"]) <= GROUND_M and abs(r["lead_m"]) <= LEADS_M[0]]
    if on:
        leads = np.abs([r["lead_m"] for r in on])
        fractions = [r["step_fraction"] for r in on]
        lines += ["", f"Of the {len(on)} within {LEADS_M[0]:g} m: |lead| median {np.median(leads):.2g} m "
                  f"(max {leads.max():.2g}), at {np.median(fractions):.2f} of the step (median; "
                  f"{min(fractions):.2f}-{max(fractions):.2f})."]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(prog="python -m bench.gaits_graze", description=__doc__.split("\n\n")[0])
    p.add_argument("--table", type=Path, default=Path("results/gaits/kneed"), help="table directory")
    p.add_argument("--out", type=Path, default=Path("results/bench/gaits_graze.json"), help="JSON output")
    args = p.parse_args(argv)
    if not (args.table / "table.csv").is_file():
        print(f"error: {args.table / 'table.csv'} does not exist", file=sys.stderr)
        return 2
    rows = survey(args.table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(dict(counts=counts(rows), rows=rows), indent=1) + "\n", encoding="utf-8")
    with atomic_path(args.out.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(rows, str(args.table)), encoding="utf-8")
    print(json.dumps(counts(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
