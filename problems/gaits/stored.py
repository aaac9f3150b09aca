"""Gaits of a gait table rebuilt from what the table stored, without solving: the winning
knee sequence's NLP iterate in the point's warm-start payload (``table.warm/``) is
unpacked on the step problem's layout, and, for a full gait, judged (re-simulated from
it) exactly as the table's solve was. Used by the report (figures from an existing
``table.csv``) and by the single-gait CLI (warm starts from the nearest solved point)."""

from __future__ import annotations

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
from problems.gaits.table_points import AXES, TableConfig, point_request, unpack_payload
from problems.gaits.walkers import AUTO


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
                       AUTO if sequence == "none" else sequence, int(_text(table, "max_iter", k, "300")))


def candidate_names(table, k: int, config: TableConfig) -> list[str]:
    """The knee sequences the payload of row ``k`` holds iterates of, in payload order."""
    text = _text(table, "candidates", k, "")
    if text:
        return [entry.split(":", 1)[0] for entry in text.split()]
    return list(config.walker.candidates(config.knee_sequence))


def stored_iterate(out: Path, table, k: int, config: TableConfig) -> tuple[GaitRequest, np.ndarray] | None:
    """(request, iterate) of row ``k``'s winning knee sequence, or None when the point has
    no usable payload (failed, written by other code, or a layout that no longer fits)."""
    point = {a: float(table[a][k]) for a in AXES}
    path = Path(out) / "table.warm" / payload_name(point)
    if not path.exists():
        return None
    stored_point, iterates = unpack_payload(load_payload(path))
    if any(not math.isclose(stored_point[a], point[a], rel_tol=1e-9, abs_tol=1e-12) for a in AXES):
        raise ValueError(f"{path}: payload of {stored_point}, but its name is that of {point}")
    request = point_request(config, point)
    if request.walker.has_knees:
        names = candidate_names(table, k, config)
        winner = _text(table, "knee_sequence", k, names[0])
        if winner not in names:
            return None
        index = names.index(winner)
        request = dataclasses.replace(request, knee_sequence=winner)
    else:
        index = 0
    w = iterates[index] if index < len(iterates) else None
    return None if w is None else (request, w)


def stored_states(out: Path, table, k: int, config: TableConfig):
    """(model, states (N, nx) at the collocation points) of row ``k``, or None."""
    found = stored_iterate(out, table, k, config)
    if found is None:
        return None
    request, w = found
    model = request.build_model()
    layout = step_layout(step_problem(request, model, request.intervals))
    if w.size != layout.size:
        return None
    values = layout.unpack(w)
    return model, np.vstack([values[f"X{i}"] for i in range(sum(1 for n in values if n.startswith("X")))])


def stored_gait(out: Path, table, k: int, config: TableConfig) -> Gait | None:
    """Row ``k``'s gait from its stored optimum, re-simulated and judged (no solve), or None."""
    found = stored_iterate(out, table, k, config)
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
