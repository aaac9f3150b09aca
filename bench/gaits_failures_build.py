"""Where a failed KW table point's wall-time budget goes before IPOPT iterates (issue 16
item 3): one point's search run exactly as the table runs it (``table_points.solve_point``,
the committed row's warm start, the table's budget), in a fresh process, with every NLP
build (``strategy._build_nlp``: the slope-parametric NLP and its expanded exact
derivatives) and every IPOPT solve traced: when it started, the wall cap it was given
(what was left of its candidate's share of the budget), its iterations and status.

Why: 81 candidate searches of the committed table's failed rows report "0 iterations,
IPOPT Maximum_WallTime_Exceeded" under a 120-s point budget. The trace shows what the
budget was spent on.

``python -m bench.gaits_failures_build [--point KMH,M,DEG] [--budget S] [--label NAME]`` writes
results/bench/gaits_failures_build.md (a point's section replaced when it is run again).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import re
import sys
import time
from pathlib import Path

from ocp.grid import Grid
from ocp.sweep_store import SweepStore, parse_index
from problems.common.atomic import atomic_path
from problems.gaits import strategy
from problems.gaits.stored import read_table, table_config
from problems.gaits.table import axis_values
from problems.gaits.table_points import solve_point, table_fields
from problems.gaits.table_touch import POINT_METHOD, stored_settings
from problems.gaits.table_version import gait_code_version
from problems.gaits.walkers import walker_task

TABLE = Path(__file__).resolve().parents[1] / "results" / "gaits" / "kneed" / "table.csv"


def traced_point(point: tuple[float, float, float], budget_s: float) -> tuple[list[str], dict, float]:
    """(trace lines, the row, whole wall time s) of the table's search at ``point`` from
    its committed row's ``warm_from`` with ``budget_s``."""
    start = time.perf_counter()
    lines: list[str] = []
    solve = strategy.CappedSolver.solve

    def traced_solve(self, guess, parameters, max_wall_time=float("inf"), duals=None, max_restorations=None):
        t = time.perf_counter()
        found = solve(self, guess, parameters, max_wall_time, duals, max_restorations)
        lines.append(f"IPOPT solve at t = {t - start:.1f} s: wall cap {max_wall_time:.3f} s -> {found.status}, "
                     f"{found.iterations} iterations, {time.perf_counter() - t:.1f} s")
        return found

    build = strategy._build_nlp.__wrapped__

    def traced_build(structure: str, expand: bool = True):
        t = time.perf_counter()
        built = build(structure, expand)
        sequence = re.search(r'"knee_sequence": "([a-z-]+)"', structure)
        lines.append(f"NLP build ({sequence.group(1) if sequence else '?'}, expanded={expand}) at t = "
                     f"{t - start:.1f} s: {time.perf_counter() - t:.1f} s")
        return built

    strategy.CappedSolver.solve = traced_solve
    strategy._build_nlp = functools.lru_cache(maxsize=strategy.SOLVER_CACHE_SIZE)(traced_build)
    walker = walker_task("kneed")
    grid = Grid(tuple((name, axis_values(spec)) for name, spec in walker.table_axes.items()))
    fields = table_fields(walker)
    store = SweepStore(TABLE, grid, fields + (POINT_METHOD,), settings=stored_settings(TABLE, fields, grid.names))
    idx = grid.index(dict(zip(grid.names, point)))
    source = parse_index(store.rows()[idx].get("warm_from", ""))
    if source is None:
        raise SystemExit(f"the committed row of {point} has no warm_from")
    config = dataclasses.replace(table_config(read_table(TABLE), "kneed"), max_point_s=budget_s)
    lines.insert(0, f"warm start: the payload of ({', '.join(f'{v:g}' for v in grid.point(source).values())})")
    row, _ = solve_point(config, dict(zip(grid.names, point)), store.payload(source))
    return lines, row, time.perf_counter() - start


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_failures_build", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--point", default="5.5,0.9,-4.3", help="km/h,m,deg of a table point (default 5.5,0.9,-4.3)")
    p.add_argument("--budget", type=float, default=120.0, help="the point's wall-time budget in s (default 120)")
    p.add_argument("--label", default="", help="a name for the code version run (e.g. before / after a change)")
    p.add_argument("--out", type=Path, default=Path("results/bench/gaits_failures_build.md"))
    args = p.parse_args(argv)
    point = tuple(float(v) for v in args.point.split(","))
    load = os.getloadavg()[0]
    cpu = time.process_time()
    lines, row, wall = traced_point(point, args.budget)
    title = (f"## {args.label + ': ' if args.label else ''}{args.point.replace(',', ' / ')} (km/h / m / deg), "
             f"budget {args.budget:g} s, gait code {gait_code_version()}")
    section = "\n".join([title, "", f"load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; "
                         f"whole search {wall:.1f} s wall, {time.process_time() - cpu:.1f} s CPU of this process "
                         "(a fresh process: no NLP built before, as in a table worker's first point or after a "
                         "hard-limit restart of the workers)", ""] + [f"- {line}" for line in lines]
                        + ["", f"row status {row['status']}; evidence: {row.get('evidence', '')[:600]}", ""])
    head = ("# Where a failed KW table point's budget goes before IPOPT iterates\n\n"
            "`python -m bench.gaits_failures_build --point KMH,M,DEG --budget S` (see its docstring).\n\n")
    old = args.out.read_text() if args.out.exists() else head
    sections = [s for s in re.split(r"(?m)^(?=## )", old[len(head):] if old.startswith(head) else "")
                if s.strip() and not s.startswith(title)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out) as tmp:
        tmp.write_text(head + "\n".join(s.rstrip() + "\n" for s in sections + [section]))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
