"""One point of a gait table: its request, the search of every candidate knee sequence
warm-started from a solved neighbour, the CSV row and the payload (iterates) that the
neighbours continue from. Used by the table CLI (:mod:`problems.gaits.table`) and by the
report (:mod:`problems.gaits.report`), which re-solves the Fig. 4.2 gaits."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ocp.solve import Solution, SolverOptions
from problems.gaits.candidates import candidate_requests
from problems.gaits.judge import Gait, best_gait, judge
from problems.gaits.request import GaitRequest
from problems.gaits.strategy import search
from problems.gaits.walkers import WalkerTask, walker_task

FIELDS = ("status", "reason", "cost", "iterations", "solve_s", "intervals_used", "resim_error", "transcription_error",
          "max_floquet", "stable",
          "period_s", "speed_resim_kmh", "step_resim_m", "pre_impact_dphi_stance", "pre_impact_dphi_swing",
          "knee_at_contact_deg", "torso_lean_deg")


@dataclass(frozen=True)
class TableConfig:
    """Everything a worker needs to solve one point (picklable)."""

    model: str
    method: str
    nodes: int
    knee_sequence: str
    max_iter: int = 300

    @property
    def walker(self) -> WalkerTask:
        return walker_task(self.model)


def point_request(config: TableConfig, point: dict) -> GaitRequest:
    return GaitRequest(model=config.model, slope_deg=point["slope_deg"], speed_kmh=point["speed_kmh"],
                       step_length=point["step_length_m"], method=config.method, nodes=config.nodes,
                       knee_sequence=config.knee_sequence)


def table_fields(walker: WalkerTask) -> tuple[str, ...]:
    """The CSV columns of a table of ``walker``'s gaits."""
    return FIELDS + walker.table_extra_fields + control_fields(walker)


def gait_row(gait: Gait, model) -> dict:
    """One CSV row: verdict, solver statistics, controls and the quantities the report uses."""
    row = {
        "status": gait.status, "reason": gait.reason, "cost": gait.solution.cost,
        "iterations": gait.solution.iterations, "solve_s": gait.solution.wall_time,
        "intervals_used": gait.request.intervals,
        "resim_error": gait.resim_error, "transcription_error": gait.transcription_error,
        "max_floquet": float(np.max(np.abs(gait.floquet))) if gait.floquet.size else math.nan,
        "stable": gait.stable, "period_s": gait.period, "speed_resim_kmh": gait.resim_speed * 3.6,
        "step_resim_m": gait.resim_step_length,
    }
    # pre-collision velocities of the two legs (Fig. 3.4), knee at contact, torso lean
    row.update(gait.request.walker.row_quantities(gait.states, model.n_q, gait.request.slope_deg))
    row.update({f"control_{k}": v for k, v in gait.controls.items()})
    return row


AXES = ("speed_kmh", "step_length_m", "slope_deg")
TABLE_REFINEMENTS = 0
"""Mesh refinements per table point: none. On the KW table (Radau-5, 54 intervals) a
refined point took 60-180 s instead of 12-21 s, and where the transcription is inexact
because the optimum grazes a knee limit mid-swing, refining to 81 and 122 intervals did
not fix it (5 km/h 0.8 m level: 5.8e-4 -> 7.8e-4); the single-gait CLI still refines."""


def pack_payload(point: dict, solutions: Sequence[Solution | None]) -> np.ndarray:
    """The point's axis values, then per candidate search its last NLP iterate (converged
    or not: still the best start a neighbour has for that knee sequence; empty if it was
    not tried) prefixed by its length: a neighbour continues each knee sequence from
    exactly its own iterate."""
    blocks = [np.array([point[a] for a in AXES] + [len(solutions)], dtype=float)]
    for solution in solutions:
        w = np.zeros(0) if solution is None else solution.w
        blocks.append(np.concatenate([[w.size], w]))
    return np.concatenate(blocks)


def unpack_payload(payload: np.ndarray) -> tuple[dict, list[np.ndarray | None]]:
    """Inverse of ``pack_payload``: (axis values, iterate per candidate or None)."""
    point = dict(zip(AXES, payload[:3]))
    iterates, at = [], 4
    for _ in range(int(payload[3])):
        size = int(payload[at])
        w = payload[at + 1:at + 1 + size]
        iterates.append(w if w.size and np.all(np.isfinite(w)) else None)
        at += 1 + size
    return point, iterates


def search_point(config: TableConfig, point: dict, warm: np.ndarray | None) -> tuple[Gait, list]:
    """Every candidate knee sequence of the configuration at ``point`` (one unless
    'auto'), each warm-started from the iterate of the same sequence in the neighbour's
    payload ``warm``; cold only without a neighbour (a cold Kneed Walker search on a slope
    takes minutes), and after the first converged candidate without the continuation path
    (one direct warm solve each). The converged candidates are then judged (re-simulated) cheapest
    first until one is solved: a costlier one cannot be the best gait. Returns (best gait,
    per candidate its ``Gait`` if judged, its ``Solution`` if only solved, None if not
    tried)."""
    request = point_request(config, point)
    warm_point, iterates = unpack_payload(warm) if warm is not None else (None, [])
    found = []
    for k, candidate in enumerate(candidate_requests(request)):
        w = iterates[k] if k < len(iterates) else None
        if w is None and warm is not None:
            found.append(None)  # the neighbour has no iterate of this sequence
            continue
        # once a candidate has converged, the others get one direct warm solve (no
        # continuation path from the neighbour): that bounds what a losing sequence costs
        converged = any(f is not None and f[3].success for f in found)
        warm_request = None if w is None or converged else dataclasses.replace(
            point_request(config, warm_point), knee_sequence=candidate.knee_sequence)
        # a failed warm start is recorded as failed rather than retried cold: that keeps a
        # table's run time bounded (the single-gait CLI does retry cold)
        options = SolverOptions(max_iter=config.max_iter if w is not None else 1000)
        found.append(search(candidate, w, warm_request, options, cold_fallback=w is None,
                            refinements=TABLE_REFINEMENTS))
    order = sorted((i for i, f in enumerate(found) if f is not None),
                   key=lambda i: (not found[i][3].success, found[i][3].cost))
    results: list = [None if f is None else f[3] for f in found]
    judged = []
    for i in order:
        results[i] = judge(*found[i])
        judged.append(results[i])
        if results[i].status == "solved":
            break
    return best_gait(judged), results


def _candidate_text(candidate: GaitRequest, result) -> str:
    if result is None:
        return f"{candidate.knee_sequence}:not-tried"
    if isinstance(result, Gait):
        return f"{candidate.knee_sequence}:{result.status}:{result.solution.cost:.6g}"
    return f"{candidate.knee_sequence}:not-judged:{result.cost:.6g}"


def solve_point(config: TableConfig, point: dict, warm: np.ndarray | None):
    """Top-level worker: solve one grid point (``search_point``); the row reports the
    best gait and lists every candidate as sequence:status:cost."""
    gait, results = search_point(config, point, warm)
    request = point_request(config, point)
    row = gait_row(gait, request.build_model())
    if config.walker.has_knees:
        row["knee_sequence"] = gait.request.knee_sequence
        row["candidates"] = " ".join(_candidate_text(c, r) for c, r in zip(candidate_requests(request), results))
    solutions = [None if r is None else (r.solution if isinstance(r, Gait) else r) for r in results]
    payload = pack_payload(point, solutions) if gait.status == "solved" else None
    return row, payload


def control_fields(walker: WalkerTask) -> tuple[str, ...]:
    """One column per control of the walker's model."""
    return tuple(f"control_{c}" for c in walker.build_model(0.0, {}).control_names)
