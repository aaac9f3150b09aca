"""Gaits of a gait table rebuilt from what the table stored, without solving: the winning
knee sequence's NLP iterate in the point's warm-start payload (``table.warm/``) is
unpacked on the step problem's layout, and, for a full gait, judged (re-simulated from
it) exactly as the table's solve was. Used by the report (figures from an existing
``table.csv``) and by the single-gait CLI (:func:`nearest_start`: warm starts from the
nearest solved point of a committed table)."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import casadi as ca
import numpy as np

from ocp.hybrid import build_step_nlp, step_layout
from ocp.solve import Solution
from ocp.sweep_store import load_payload, payload_name
from problems.gaits.judge import Gait, judge
from problems.gaits.request import GaitRequest, targets
from problems.gaits.step import step_problem
from problems.gaits.table_points import AXES, MAX_POINT_S, TableConfig, point_request, unpack_duals, unpack_payload
from problems.gaits.walkers import AUTO


def read_table(path: Path) -> dict[str, np.ndarray]:
    """The table CSV as columns; numbers as floats (NaN where empty), text as str arrays."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError("the table has no points")
    columns = {}
    for name in rows[0]:
        values = [r[name] for r in rows]
        try:
            columns[name] = np.array([_number(v) for v in values])
        except ValueError:
            columns[name] = np.array(values)
    return columns


def _number(text: str) -> float:
    if text in ("", "None"):
        return math.nan
    if text in ("True", "False"):
        return float(text == "True")
    return float(text)


def _text(table, name: str, k: int, default: str) -> str:
    if name not in table:
        return default
    value = table[name][k]
    if isinstance(value, (float, np.floating)):
        return default if math.isnan(value) else (str(int(value)) if float(value).is_integer() else repr(float(value)))
    return str(value) or default


def table_config(table, model: str, k: int = 0) -> TableConfig:
    """The configuration row ``k`` of ``table`` (columns, see ``report.read_table``) was
    computed with; tables written before the settings columns existed get the defaults."""
    sequence = _text(table, "knee_sequence_setting", k, AUTO)
    return TableConfig(model, _text(table, "method", k, "hermite-simpson"), int(_text(table, "intervals", k, "0")),
                       AUTO if sequence == "none" else sequence, int(_text(table, "max_iter", k, "300")),
                       float(_text(table, "max_point_s", k, repr(MAX_POINT_S))))


def table_mesh(csv_path: Path) -> dict[str, object]:
    """The collocation method and intervals a table's points were requested with
    (``GaitRequest`` keywords ``method``, ``nodes``; 0 nodes: the walker's default)."""
    with open(csv_path, newline="") as f:
        first = next(csv.DictReader(f), None)
    if first is None:
        raise ValueError(f"{csv_path}: the table has no points")
    return {"method": first.get("method") or "hermite-simpson", "nodes": int(first.get("intervals") or 0)}


def candidates_at(table_path: Path, request: GaitRequest) -> list[list[str]]:
    """The ``candidates`` entries (``NAME:VERDICT[:COST]``, split at ':') of the table row at
    exactly ``request``'s point (speed km/h, step length m, slope deg), where that row was
    computed on the request's method and intervals; empty elsewhere (no such column, point or
    mesh), so a caller never reads another mesh's verdicts as its own."""
    rows = read_table(table_path)
    if "candidates" not in rows:
        return []
    point = {"speed_kmh": request.speed_kmh, "step_length_m": request.step_length, "slope_deg": request.slope_deg}
    if any(v is None for v in point.values()):
        return []
    at = [k for k in range(len(rows["status"]))
          if all(math.isclose(float(rows[a][k]), v, rel_tol=1e-9, abs_tol=1e-9) for a, v in point.items())]
    if not at:
        return []
    config = table_config(rows, request.model, at[0])
    if (config.method, config.nodes or request.walker.default_intervals) != (request.method, request.intervals):
        return []
    return [entry.split(":") for entry in str(rows["candidates"][at[0]]).split() if ":" in entry]


def candidate_names(table, k: int, config: TableConfig) -> list[str]:
    """The knee sequences the payload of row ``k`` holds iterates of, in payload order."""
    text = _text(table, "candidates", k, "")
    if text:
        return [entry.split(":", 1)[0] for entry in text.split()]
    return list(config.walker.candidates(config.knee_sequence))


def stored_iterates(warm_dir: Path, table, k: int, config: TableConfig) -> dict[str, np.ndarray]:
    """Knee sequence -> stored NLP iterate of row ``k`` (empty: failed point, no payload)."""
    point = {a: float(table[a][k]) for a in AXES}
    path = Path(warm_dir) / payload_name(point)
    if not path.exists():
        return {}
    stored_point, iterates = unpack_payload(load_payload(path))
    if any(not math.isclose(stored_point[a], point[a], rel_tol=1e-9, abs_tol=1e-12) for a in AXES):
        raise ValueError(f"{path}: payload of {stored_point}, but its name is that of {point}")
    return {name: w for name, w in zip(candidate_names(table, k, config), iterates) if w is not None}


def stored_duals(warm_dir: Path, table, k: int, config: TableConfig) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Knee sequence -> IPOPT multipliers (lam_g, lam_x) of row ``k``'s winning
    candidate, when its payload stores them (empty otherwise)."""
    path = Path(warm_dir) / payload_name({a: float(table[a][k]) for a in AXES})
    if not path.exists():
        return {}
    found = unpack_duals(load_payload(path))
    names = candidate_names(table, k, config)
    if found is None or not 0 <= found[0] < len(names):
        return {}
    return {names[found[0]]: (found[1], found[2])}


def stored_iterate(warm_dir: Path, table, k: int, config: TableConfig) -> tuple[GaitRequest, np.ndarray] | None:
    """(request, iterate) of row ``k``'s winning knee sequence, or None when the point has
    no usable payload (failed, or written by other code)."""
    iterates = stored_iterates(warm_dir, table, k, config)
    request = point_request(config, {a: float(table[a][k]) for a in AXES})
    used = _text(table, "intervals_used", k, "")
    if used:                                   # the mesh the point's search ended on (refinement)
        request = dataclasses.replace(request, nodes=int(used))
    name = request.knee_sequence
    if request.walker.has_knees:
        name = _text(table, "knee_sequence", k, "")
        request = dataclasses.replace(request, knee_sequence=name)
    return (request, iterates[name]) if name in iterates else None


def nearest_start(csv_path: Path, request: GaitRequest) -> tuple[str, dict[str, tuple]] | None:
    """Warm starts for ``request`` from the table at ``csv_path``: for each knee sequence
    the request searches, the stored optimum of the nearest solved point where that
    sequence converged. Returns (description, knee sequence -> (iterate, the request it
    solved[, its IPOPT multipliers (lam_g, lam_x)])): the multipliers when the point's
    payload stores them (its winning sequence, :func:`table_points.pack_payload`), or None when the table cannot serve it (a limit cycle, fixed controls or
    parameter overrides, another walker, method or interval count, a request outside the
    table's range, or no stored optimum). Distance: grid steps along each axis; between
    points equally far, the one on the request's own slope first (a continuation in speed
    or step length on one slope converges where one across a slope step failed: from the
    solved 4 km/h 0.5 m +4.3 deg optimum to 4.5 and 5 km/h, +4.3, in 85 and 26 IPOPT
    iterations, where the table's searches from 4.5 / 5 km/h 0.5 m +2.15 deg ran out of
    time; bench.gaits_uphill chain strike-release-speed-0.5), then table order."""
    if request.limit_cycle or request.fixed_controls or request.params:
        return None
    table = read_table(csv_path)
    config = table_config(table, request.model)
    controls = request.build_model().control_names
    if any(f"control_{c}" not in table for c in controls) or config.method != request.method or \
            (config.nodes or request.walker.default_intervals) != request.intervals:
        return None
    want = {"speed_kmh": request.speed_kmh, "step_length_m": request.step_length, "slope_deg": request.slope_deg}
    distance = np.zeros(len(table["status"]))
    for axis, value in want.items():
        values = np.unique(table[axis])
        if not values[0] - 1e-9 <= value <= values[-1] + 1e-9:
            return None
        step = float(np.min(np.diff(values))) if len(values) > 1 else 1.0
        distance += ((table[axis] - value) / step) ** 2
    wanted = set(request.walker.candidates(request.knee_sequence))
    starts: dict[str, tuple[np.ndarray, GaitRequest]] = {}
    where: dict[str, str] = {}
    off_slope = np.abs(np.asarray(table["slope_deg"], dtype=float) - request.slope_deg) > 1e-9
    for k in (int(k) for k in np.lexsort((off_slope, np.round(distance, 9)))):
        if table["status"][k] != "solved" or wanted <= set(starts):
            continue
        converged = converged_sequences(table, k, config)
        fresh = {name: w for name, w in stored_iterates(Path(csv_path).with_suffix(".warm"), table, k, config).items()
                 if name in wanted and name in converged and name not in starts}
        if not fresh:
            continue
        point = {a: float(table[a][k]) for a in AXES}
        solved = point_request(config, point)
        used = _text(table, "intervals_used", k, "")
        if used:
            solved = dataclasses.replace(solved, nodes=int(used))
        duals = stored_duals(Path(csv_path).with_suffix(".warm"), table, k, config)
        for name, w in fresh.items():
            starts[name] = (w, dataclasses.replace(solved, knee_sequence=name)) + ((duals[name],) if name in duals else ())
            where[name] = ", ".join(f"{point[a]:g}" for a in AXES)
    if not starts:
        return None
    points = "; ".join(f"{name} from ({at})" for name, at in where.items()) if request.walker.has_knees else \
        f"({next(iter(where.values()))})"
    return f"the nearest solved table point(s) {points} km/h, m, deg of {csv_path}", starts


def converged_sequences(table, k: int, config: TableConfig) -> set[str]:
    """The knee sequences whose search converged at row ``k`` (its 'candidates' entries
    'solved' or 'not-judged'; without that column, the row's own sequence)."""
    text = _text(table, "candidates", k, "")
    if not text:
        return set(candidate_names(table, k, config))
    return {e.split(":")[0] for e in text.split() if e.split(":")[1] in ("solved", "not-judged")}


def stored_states(warm_dir: Path, table, k: int, config: TableConfig):
    """(model, states (N, nx) at the collocation points) of row ``k``, or None."""
    found = stored_iterate(warm_dir, table, k, config)
    if found is None:
        return None
    request, w = found
    model = request.build_model()
    layout = step_layout(step_problem(request, model, request.intervals))
    if w.size != layout.size:
        return None
    values = layout.unpack(w)
    return model, np.vstack([values[f"X{i}"] for i in range(sum(1 for n in values if n.startswith("X")))])


def stored_gait(warm_dir: Path, table, k: int, config: TableConfig) -> Gait | None:
    """Row ``k``'s gait from its stored optimum, re-simulated and judged (no solve), or None."""
    found = stored_iterate(warm_dir, table, k, config)
    if found is None:
        return None
    request, w = found
    model = request.build_model()
    problem = step_problem(request, model, request.intervals)
    nlp = build_step_nlp(problem)
    if w.size != nlp.layout.size:
        return None
    names = list(nlp.outputs)
    outputs = ca.Function("outputs", [nlp.w, nlp.parameters], [nlp.outputs[n] for n in names])
    values = dict(nlp.layout.unpack(w))
    values.update({n: np.asarray(v) for n, v in zip(names, outputs.call([w, np.array(targets(request))]))})
    solution = Solution(success=True, status="stored optimum of the table", cost=float(table["cost"][k]),
                        iterations=int(table["iterations"][k]), wall_time=0.0, constraint_violation=math.nan,
                        values=values, w=w, lam_g=np.zeros(0), lam_x=np.zeros(0))
    return judge(request, model, problem, solution)


def stored_control_multipliers(warm_dir: Path, table, k: int, config: TableConfig) -> dict[str, float] | None:
    """Control name -> IPOPT bound multiplier (``lam_x`` on the control block; negative:
    the lower bound pushes, positive: the upper) of row ``k``'s winning knee sequence, or
    None when its payload stores no multipliers (points solved before they were stored)."""
    stored = stored_duals(warm_dir, table, k, config)
    found = stored_iterate(warm_dir, table, k, config) if stored else None
    duals = stored.get(found[0].knee_sequence) if found is not None else None
    if duals is None:
        return None
    request = found[0]
    model = request.build_model()
    layout = step_layout(step_problem(request, model, request.intervals))
    if duals[1].size != layout.size:
        return None
    return dict(zip(model.control_names, np.ravel(layout.unpack(duals[1])["P"]).tolist()))


def bound_activity(warm_dir: Path, table, walker, group: tuple[str, ...] = (), value_tol: float = 1e-6,
                   multiplier_tol: float = 1e-8) -> dict:
    """Which control bounds the solved rows of ``table`` touch: per control, the rows whose
    value lies within ``value_tol`` of its lower/upper bound, and, of the rows whose payload
    stores IPOPT multipliers, those with a bound multiplier above ``multiplier_tol``.

    Why: a KKT point whose bound multipliers are zero is a KKT point with that bound
    removed too, so these counts say which optima a relaxed bound would leave unchanged
    (``rows_off_bounds``: solved rows with no control within ``value_tol`` of a bound;
    ``group``: also the rows where any of those controls is on a bound, by value and by
    multiplier, e.g. the passive-element bounds an uphill gait would need relaxed, and per
    slope the median |multiplier| of each group control: how hard its bound pushes)."""
    config = table_config(table, walker.name)
    solved = [int(k) for k in np.flatnonzero(table["status"] == "solved")]
    counts = {name: {"at_lower": 0, "at_upper": 0, "nonzero_multiplier": 0} for name in walker.control_bounds}
    off_bounds, with_multipliers, group_value, group_multiplier = 0, 0, 0, 0
    by_slope: dict[str, dict[str, list[float]]] = {}
    for k in solved:
        touched, in_group = False, False
        for name, (lo, hi) in walker.control_bounds.items():
            value = float(table[f"control_{name}"][k])
            counts[name]["at_lower"] += abs(value - lo) <= value_tol
            counts[name]["at_upper"] += abs(value - hi) <= value_tol
            on = abs(value - lo) <= value_tol or abs(value - hi) <= value_tol
            touched |= on
            in_group |= on and name in group
        off_bounds += not touched
        group_value += in_group
        multipliers = stored_control_multipliers(warm_dir, table, k, config)
        if multipliers is not None:
            with_multipliers += 1
            for name, m in multipliers.items():
                counts[name]["nonzero_multiplier"] += abs(m) > multiplier_tol
            group_multiplier += any(abs(multipliers[name]) > multiplier_tol for name in group)
            slope = by_slope.setdefault(f"{float(table['slope_deg'][k]):g}", {name: [] for name in group})
            for name in group:
                slope[name].append(abs(multipliers[name]))
    return {"solved_rows": len(solved), "rows_off_bounds": off_bounds, "rows_with_multipliers": with_multipliers,
            "value_tol": value_tol, "multiplier_tol": multiplier_tol,
            "bounds": {name: list(b) for name, b in walker.control_bounds.items()}, "per_control": counts,
            "group": list(group), "group_rows_on_bound": group_value, "group_rows_nonzero_multiplier": group_multiplier,
            "group_median_abs_multiplier_by_slope": {
                s: {"rows": len(next(iter(v.values()))), **{n: float(np.median(m)) for n, m in v.items()}}
                for s, v in sorted(by_slope.items(), key=lambda kv: float(kv[0]))}}
