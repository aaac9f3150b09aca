"""Which passive-element bounds bind at the edge of a gait table's solved region, read from
the stored optima (issue 16 item 2: the limit that binds, in numbers).

A failed row can only say which controls its last iterate left *on* a bound. The solved
rows say more: their stored payload (``table.warm/``) holds the winning knee sequence's
optimum and its IPOPT multipliers, so for each passive control (``PASSIVE``: stance-knee
stiffness kK1 and damping dK1, torso damping dTo, lower bound 0: the Kneed Walker's
elements are passive) its value and its bound multiplier ``lam_x`` are known at an
optimum. A multiplier is the cost's sensitivity to the bound (cost units per control unit;
negative: the lower bound pushes): a bound that pushes hard at the solved points next to
a cluster of failures is the limit the optimum wants to cross there (it would need a
negative stiffness or damping, an active element).

:func:`edge_lines` compares, per cluster of failed rows (slope and speed band), the solved
grid neighbours of its failed rows (the *edge*) with the table's other solved rows: how
many have each passive control on its bound and the multipliers' magnitudes (median and
max). Nothing is solved; payloads are only read and unpacked on the NLP layout.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ocp.hybrid import step_layout
from ocp.sweep_store import load_payload, payload_name
from problems.gaits.step import step_problem
from problems.gaits.strategy import REFINE_FACTOR
from problems.gaits.table_ladder import dict_request
from problems.gaits.table_near import STORED_REFINEMENTS
from problems.gaits.table_points import AXES, TableConfig, unpack_duals, unpack_payload_sources

PASSIVE = ("kK1", "dK1", "dTo")
BOUND_TOL = 1e-6
"""A control within this of its lower bound 0 is on it (the table's ``bound_activity``)."""
GRID_STEPS = {"speed_kmh": 0.5, "step_length_m": 0.1, "slope_deg": 2.15}
"""The KW grid's steps (km/h, m, deg): a neighbour is one step away along one axis."""


def _layout(config: TableConfig, point: Mapping[str, float], sequence: str, intervals: int, layouts: dict):
    """(control names, NLP layout) of ``sequence`` on ``intervals`` (the layout does not
    depend on the point's targets: built once per sequence and mesh into ``layouts``)."""
    if (sequence, intervals) not in layouts:
        request = dict_request(config, point, sequence)
        model = request.build_model()
        layouts[sequence, intervals] = model.control_names, step_layout(step_problem(request, model, intervals))
    return layouts[sequence, intervals]


def passive_at_optimum(config: TableConfig, payload: np.ndarray,
                       layouts: dict | None = None) -> dict[str, tuple[float, float]] | None:
    """Passive control -> (value, bound multiplier) of the winning optimum stored in a solved
    point's ``payload`` (``layouts``: a cache for :func:`_layout`); None when the payload has no multipliers or fits no mesh of the
    table (a touch retry's optimum has another layout)."""
    point, found = unpack_payload_sources(payload)
    duals = unpack_duals(payload)
    if duals is None or duals[0] >= len(found) or found[duals[0]] is None:
        return None
    sequence = config.walker.candidates(config.knee_sequence)[duals[0]]
    w, lam_x = found[duals[0]][1], duals[2]
    intervals, layouts = config.nodes or config.walker.default_intervals, {} if layouts is None else layouts
    for _ in range(STORED_REFINEMENTS + 1):
        names, layout = _layout(config, point, sequence, intervals, layouts)
        if layout.size == w.size == lam_x.size:
            values = np.ravel(layout.unpack(w)["P"])
            multipliers = np.ravel(layout.unpack(lam_x)["P"])
            return {n: (float(values[k]), float(multipliers[k])) for k, n in enumerate(names) if n in PASSIVE}
        intervals = int(math.ceil(REFINE_FACTOR * intervals))
    return None


def _key(row: Mapping[str, str]) -> tuple[float, float, float]:
    return tuple(float(row[a]) for a in AXES)


def neighbours(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """One grid step apart along exactly one axis."""
    steps = [abs(x - y) / GRID_STEPS[n] for n, x, y in zip(AXES, a, b)]
    return sum(s > 1e-6 for s in steps) == 1 and all(s < 1 + 1e-6 for s in steps)


def _stats(entries: Sequence[dict[str, tuple[float, float]]]) -> str:
    parts = []
    for name in PASSIVE:
        on = [abs(e[name][1]) for e in entries if abs(e[name][0]) <= BOUND_TOL]
        text = f"{name} on 0 at {len(on)} of {len(entries)}"
        if on:
            text += f", |multiplier| median {statistics.median(on):.2g}, max {max(on):.2g}"
        parts.append(text)
    return "; ".join(parts)


def edge_lines(directory: Path, config: TableConfig, rows: Sequence[Mapping[str, str]],
               clusters: Mapping[str, Sequence[Mapping[str, str]]]) -> list[str]:
    """Markdown lines: per named cluster of failed rows, the passive bounds at its edge (the
    solved grid neighbours of its rows) beside the table's other solved rows."""
    optima, layouts = {}, {}
    for r in rows:
        if r["status"] == "solved" and "+touch:" not in r.get("candidates", ""):
            path = Path(directory) / "table.warm" / payload_name(dict(zip(AXES, _key(r))))
            if path.is_file():
                found = passive_at_optimum(config, load_payload(path), layouts)
                if found is not None:
                    optima[_key(r)] = found
    lines = ["| cluster | solved points | passive bounds at the optima (value within 1e-6 of 0; bound multiplier) |",
             "|---|---|---|"]
    edges = set()
    for name, failed in clusters.items():
        edge = sorted({p for p in optima for f in failed if neighbours(p, _key(f))})
        edges.update(edge)
        lines.append(f"| {name}: edge ({len(failed)} failed rows) | {len(edge)} | "
                     f"{_stats([optima[p] for p in edge]) if edge else 'none'} |")
    rest = [optima[p] for p in optima if p not in edges]
    lines.append(f"| all other solved rows | {len(rest)} | {_stats(rest)} |")
    return lines


def continuation_lines(path: Path) -> list[str]:
    """Per section of a continuation bench's markdown (``bench.gaits_uphill``: one table per
    ladder, rows '| km/h | m | deg | IPOPT | iterations | cost | multipliers | controls on a
    bound | judge |'), the last converged step and the step after it, with their controls
    on a bound (value, bound multiplier), and the steps judged a gait; [] when the file does
    not exist."""
    if not Path(path).is_file():
        return []
    lines, section, steps = [], "", []

    def close() -> None:
        good = [k for k, s in enumerate(steps) if s[3] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")]
        if section and good:
            last = steps[good[-1]]
            text = f"- {section}: last converged {last[0]} km/h {last[1]} m {last[2]} deg, on a bound {last[7] or 'none'}"
            if good[-1] + 1 < len(steps):
                nxt = steps[good[-1] + 1]
                text += f"; next {nxt[2]} deg IPOPT {nxt[3]}, on a bound {nxt[7] or 'none'}"
            judged = [f"{s[0]} km/h {s[1]} m {s[2]} deg" for s in steps if s[8].startswith("solved")]
            lines.append(text + (f"; judged a gait (both gates) at {', '.join(judged)}" if judged else ""))

    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            close()
            section, steps = line[3:].strip(), []
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 9 and cells[0].replace(".", "", 1).isdigit():
            steps.append(cells)
    close()
    return lines


def reach_lines(path: Path, rows: Sequence[Mapping[str, str]]) -> list[str]:
    """The summary table of a speed-continuation bench's markdown (``bench.gaits_reach``:
    '| deg | m | knee sequence | seed km/h | farthest converged km/h | exact gaits at km/h |
    first not converged km/h | controls on a bound | finished |'), one line per chain, with
    the exact gaits that are unsolved rows of ``rows``; [] when the file does not exist."""
    if not Path(path).is_file():
        return []
    failed = {(round(float(r["slope_deg"]), 2), round(float(r["step_length_m"]), 2), round(float(r["speed_kmh"]), 2))
              for r in rows if r["status"] != "solved"}
    lines = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 9 or not cells[0][:1] in "+-" or not cells[1].replace(".", "", 1).isdigit():
            continue
        exact = [v.strip() for v in cells[5].split(",") if v.strip().replace(".", "", 1).isdigit()]
        holes = [v for v in exact if (round(float(cells[0]), 2), round(float(cells[1]), 2), round(float(v), 2)) in failed]
        lines.append(f"- {cells[0]} deg, {cells[1]} m, {cells[2]} from {cells[3]} km/h: converged to {cells[4]} km/h, "
                     f"exact gaits (both gates) at {cells[5]} km/h, of them unsolved rows of this table: "
                     f"{', '.join(holes) or 'none'}; first not converged {cells[6]}; on a bound at the farthest: {cells[7]}")
    return lines


DAMPERS = "## The dampers' lower bounds relaxed"
"""The heading of ``bench.gaits_chain``'s table (``results/bench/gaits_chain.md``): each
grid point's chain with the stance-knee and torso dampers allowed below 0."""


def damper_lines(path: Path, rows: Sequence[Mapping[str, str]]) -> list[str]:
    """The rows of ``bench.gaits_chain``'s relaxed-damper table ('| km/h, m, deg | table |
    relaxed chain | verdict | dK1, dTo | damper J/kg per step | raising the lower bounds |')
    at the unsolved rows of ``rows``, as a markdown table without the bench's own (dated)
    'table' column; [] when the file or the table does not exist."""
    if not Path(path).is_file():
        return []
    failed = {tuple(round(float(r[a]), 2) for a in ("speed_kmh", "step_length_m", "slope_deg"))
              for r in rows if r["status"] != "solved"}
    lines, inside = [], False
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        inside = line.startswith(DAMPERS) or (inside and not line.startswith("#"))
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if not inside or len(cells) != 7:
            continue
        try:
            point = tuple(round(float(v), 2) for v in cells[0].split(","))
        except ValueError:
            point = None
        if point is None and cells[0].startswith("km/h"):
            lines += ["| " + " | ".join(cells[:1] + cells[2:]) + " |", "|---|---|---|---|---|---|"]
        elif point in failed:
            lines.append("| " + " | ".join(cells[:1] + cells[2:]) + " |")
    return lines if len(lines) > 2 else []
