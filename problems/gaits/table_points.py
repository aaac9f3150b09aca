"""One point of a gait table: its request, the search of every candidate knee sequence
warm-started from a solved neighbour, the CSV row and the payload (iterates) that the
neighbours continue from. Used by the table CLI (:mod:`problems.gaits.table`) and by the
report (:mod:`problems.gaits.report`), which re-solves the Fig. 4.2 gaits."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ocp.hybrid import step_layout
from ocp.solve import Solution, SolverOptions
from problems.gaits.candidates import candidate_requests
from problems.gaits.judge import TRANSCRIPTION_TOL, Gait, best_gait, judge
from problems.gaits.request import GaitRequest
from problems.gaits.strategy import cached_solver, search
from problems.gaits.step import step_problem
from problems.gaits.table_evidence import candidate_text, evidence_text
from problems.gaits.table_journal import journal_writer, mark_started
from problems.gaits.touch import touch_retry
from problems.gaits.walkers import WalkerTask, resequenced_guess, walker_task

FIELDS = ("status", "reason", "cost", "iterations", "solve_s", "intervals_used", "resim_error", "transcription_error",
          "max_floquet", "stable",
          "period_s", "speed_resim_kmh", "step_resim_m", "pre_impact_dphi_stance", "pre_impact_dphi_swing",
          "knee_at_contact_deg", "torso_lean_deg")


MAX_POINT_S = 600.0
"""Wall-time budget of one table point (s), shared among its candidate knee sequences:
every IPOPT solve of the point is capped at its candidate's share of what is left
(``search_point``). One unbudgeted point once took 810 s (5.5 km/h, 0.7 m, +4.3 deg,
strike-release: infeasible); solved points took at most 138 s at load 5-10, and the
machine ran at load 40-50 while the table was finished."""


@dataclass(frozen=True)
class TableConfig:
    """Everything a worker needs to solve one point (picklable)."""

    model: str
    method: str
    nodes: int
    knee_sequence: str
    max_iter: int = 300
    max_point_s: float = MAX_POINT_S
    touch: bool = False
    """The touch retry stage (``problems.gaits.table_touch``): a 'thesis' candidate that
    converged but whose transcription fails is re-solved with a touch of the knee limit its
    exact flow grazes (``problems.gaits.touch``), within the point's budget."""
    only: str | None = None
    """A knee sequence to search alone (the other candidates 'not tried', their payload
    blocks kept in place): the touch retry stage retries the sequence that converged, with
    the point's whole budget."""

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


POINT_POLICY = "warm-no-cold-fallback"
"""How a table point searches (recorded per row, ``table.table_settings``): a candidate
with no start from the neighbour at all is solved cold; one with a warm start (its own
sequence's iterate, a carried or a converted one) that fails is recorded failed, never
retried cold. Before (df44c21's rows) a converted start (bent-contact from strike-release)
fell back to a cold solve: none of the table's 153 solved rows came from a cold start
(its 2 bent-contact gaits converged warm from converted starts, 215 and 73 iterations),
while bent-contact's cold fallbacks solved nothing (``bench.gaits --failures``: a failed
point 34.6 -> 20.0 s). Skipping bent-contact wherever strike-release fails would be
faster (~15 vs ~19 min projected on idle cores) but loses exactly those 2 gaits."""

AXES = ("speed_kmh", "step_length_m", "slope_deg")
TABLE_REFINEMENTS = 0
"""Mesh refinements per table point: none. On the KW table (Radau-5, 54 intervals) a
refined point took 60-180 s instead of 12-21 s, and where the transcription is inexact
because the optimum grazes a knee limit mid-swing, refining to 81 and 122 intervals did
not fix it (5 km/h 0.8 m level: 5.8e-4 -> 7.8e-4); the single-gait CLI still refines."""


def pack_payload(point: dict, solutions: Sequence[Solution | None],
                 carried: Sequence[tuple[dict, np.ndarray] | None] = (), winner: int | None = None) -> np.ndarray:
    """The point's axis values, then per candidate search its last NLP iterate (converged
    or not: still the best start a neighbour has for that knee sequence; empty if it was
    not tried) prefixed by its length: a neighbour continues each knee sequence from
    exactly its own iterate. ``carried[k]`` (the point it solved, iterate) stands in for
    an untried candidate k: the neighbour's iterate passed on, so that a sequence tried
    only where another fails (``thesis``) still has a warm start several points away.
    With any carried iterate the payload records per candidate the point its iterate
    belongs to (the candidate count is stored negated to say so). After the blocks, for
    the winning candidate ``winner``, its IPOPT multipliers: ``[winner, len(lam_g),
    len(lam_x), lam_g, lam_x]`` (a warm start with them takes about half the iterations,
    ``bench.gaits_warm``); payloads written before end after the blocks."""
    carried = list(carried) + [None] * (len(solutions) - len(carried))
    blocks_of = []
    for solution, passed in zip(solutions, carried):
        if solution is not None:
            blocks_of.append((point, solution.w))
        elif passed is not None:
            blocks_of.append(passed)
        else:
            blocks_of.append((point, np.zeros(0)))
    with_sources = any(src is not point for src, _ in blocks_of)
    count = -len(solutions) if with_sources else len(solutions)
    blocks = [np.array([point[a] for a in AXES] + [count], dtype=float)]
    for src, w in blocks_of:
        source = [src[a] for a in AXES] if with_sources else []
        blocks.append(np.concatenate([[w.size], source, w]))
    if winner is not None and solutions[winner] is not None:
        lam_g, lam_x = (np.asarray(v, dtype=float).ravel() for v in (solutions[winner].lam_g, solutions[winner].lam_x))
        if lam_g.size + lam_x.size and np.all(np.isfinite(lam_g)) and np.all(np.isfinite(lam_x)):
            blocks.append(np.concatenate([[winner, lam_g.size, lam_x.size], lam_g, lam_x]))
    return np.concatenate(blocks)


def unpack_payload_sources(payload: np.ndarray) -> tuple[dict, list[tuple[dict, np.ndarray] | None]]:
    """Inverse of ``pack_payload``: (axis values, per candidate (the point its iterate
    solved, iterate) or None)."""
    point = dict(zip(AXES, payload[:3]))
    count = int(payload[3])
    with_sources = count < 0
    found, at = [], 4
    for _ in range(abs(count)):
        size = int(payload[at])
        at += 1
        source = point
        if with_sources:
            source = dict(zip(AXES, payload[at:at + 3]))
            at += 3
        w = payload[at:at + size]
        found.append((source, w) if w.size and np.all(np.isfinite(w)) else None)
        at += size
    return point, found


def unpack_duals(payload: np.ndarray) -> tuple[int, np.ndarray, np.ndarray] | None:
    """(winning candidate, lam_g, lam_x) stored after the blocks by ``pack_payload``, or
    None (a payload written without them)."""
    count = int(payload[3])
    at = 4
    for _ in range(abs(count)):
        at += 1 + (3 if count < 0 else 0) + int(payload[at])
    if payload.size < at + 3:
        return None
    winner, n_g, n_x = (int(v) for v in payload[at:at + 3])
    at += 3
    if payload.size != at + n_g + n_x:
        return None
    return winner, payload[at:at + n_g].copy(), payload[at + n_g:].copy()


def unpack_payload(payload: np.ndarray) -> tuple[dict, list[np.ndarray | None]]:
    """(axis values, per candidate the point's own iterate or None): iterates carried
    from another point are left out (they are not this point's optima)."""
    point, found = unpack_payload_sources(payload)
    own = [None if f is None or any(not math.isclose(f[0][a], point[a], rel_tol=1e-12, abs_tol=1e-12)
                                    for a in AXES) else f[1] for f in found]
    return point, own


def search_point(config: TableConfig, point: dict, warm: np.ndarray | None,
                 note: Callable[[str], None] | None = None) -> tuple[Gait, list, list[str], list]:
    """Every candidate knee sequence of the configuration at ``point`` (one unless
    'auto' or 'thesis'), each warm-started from the iterate of the same sequence in the
    neighbour's payload ``warm``.

    A candidate the neighbour has no iterate of starts from the neighbour's iterate of
    another sequence re-cut into its phases, else cold (for a Kneed Walker on a slope:
    level ground first, continued to the slope; minutes), unless an earlier candidate
    already converged; after the first converged candidate the others get one direct warm
    solve each (no continuation path from the neighbour), which bounds what a losing
    sequence costs. With 'thesis' only a solved earlier candidate counts: one that
    converged but failed the judge (e.g. a grazing knee) is no reason to skip the next. A
    failed warm start, converted ones included, is recorded as failed rather than retried
    cold (``POINT_POLICY``), which keeps the table's run time bounded (the single-gait CLI
    does retry cold).
    'thesis' is a preference order: each candidate is judged as soon as it is solved and
    the first solved one ends the point. Otherwise the converged candidates are judged
    (re-simulated) cheapest first until one is solved: a costlier one cannot be the best
    gait. Every IPOPT solve of a candidate is capped at an equal share of what is left of
    the point's wall-time budget ``config.max_point_s`` among the candidates still to come
    (the last one gets all of it); a candidate reached after the budget is spent is not
    tried.

    Returns (best gait, per candidate its ``Gait`` if judged, its ``Solution`` if only
    solved, None if not tried, per candidate the start it was given: 'warm from
    (km/h, m, deg)', 'cold', or why it was not tried, per candidate the neighbour's
    (point, iterate) to pass on when it was not tried, else None). ``note(text)`` is told
    each candidate's start before its search and its evidence after (the point's journal,
    :mod:`problems.gaits.table_journal`)."""
    note = note or (lambda text: None)
    deadline = time.perf_counter() + config.max_point_s
    request = point_request(config, point)
    _, iterates = unpack_payload_sources(warm) if warm is not None else (None, [])
    duals = unpack_duals(warm) if warm is not None else None
    ordered = config.walker.first_solved_wins(config.knee_sequence)
    found: list = []
    results: list = []
    starts: list[str] = []
    carried: list = []
    candidates = candidate_requests(request)
    for k, candidate in enumerate(candidates):
        warm_point, w = iterates[k] if k < len(iterates) and iterates[k] is not None else (None, None)
        # (thesis: an earlier sequence that converged but was not solved does not count)
        converged = not ordered and any(f is not None and f[3].success for f in found)
        remaining = deadline - time.perf_counter()
        skip = (f"not tried: this search retries {config.only} only" if config.only not in (None, candidate.knee_sequence)
                else "not tried: an earlier sequence was solved" if ordered and any(
                    isinstance(r, Gait) and r.status == "solved" for r in results)
                else "not tried: no neighbour iterate and an earlier sequence converged" if w is None and converged
                else f"not tried: the point's {config.max_point_s:.0f} s budget was spent" if remaining <= 0
                else None)
        if skip:
            found.append(None)
            results.append(None)
            starts.append(skip)
            carried.append(None if w is None else (warm_point, w))
            note(evidence_text(candidate, None, skip))
            continue
        carried.append(None)
        converted = None
        if w is None and not converged:
            converted = _converted_start(config, candidate, iterates)
        start = "warm from" if w is not None else "cold"
        if converted is not None:
            warm_point, w, other = converted
            start = f"warm from the {other} iterate, converted, of"
        warm_request = None if w is None or converged else dataclasses.replace(
            point_request(config, warm_point), knee_sequence=candidate.knee_sequence)
        starts.append(start if w is None else
                      f"{start} ({warm_point['speed_kmh']:g} km/h, {warm_point['step_length_m']:g} m, "
                      f"{warm_point['slope_deg']:g} deg)")
        # an equal share of what is left for each candidate still to come, so that a
        # hopeless first sequence (strike-release uphill: infeasible) cannot spend it all
        share = remaining / (len(candidates) - k)
        options = SolverOptions(max_iter=config.max_iter if w is not None else 1000,
                                extra={"max_wall_time": max(1.0, share)})
        if converted is not None and warm_point != point:
            # the re-cut iterate is solved where it came from first (there the other
            # sequence's optimum was feasible), then continued to this point
            at_source = search(warm_request, w, None, options, cold_fallback=False, refinements=TABLE_REFINEMENTS)[3]
            starts[-1] += f" (there: IPOPT {at_source.status})"
            if at_source.success:
                w = at_source.w
        # the neighbour's multipliers go with its own optimum of the same sequence (about half
        # the iterations, bench.gaits_warm); never with a re-cut or carried iterate
        warm_duals = (duals[1], duals[2]) if duals is not None and duals[0] == k and converted is None \
            and warm_point is not None and start == "warm from" and k < len(iterates) and iterates[k] is not None \
            and all(math.isclose(warm_point[a], warm[i], abs_tol=1e-12) for i, a in enumerate(AXES)) else None
        if warm_duals is not None:
            starts[-1] += " with its multipliers"
        note(f"{candidate.knee_sequence} {starts[-1]}: started, wall cap {share:.0f} s")
        # POINT_POLICY: cold only without any start; a failed warm start (own, carried or
        # converted) is not retried cold
        found.append(search(candidate, w, warm_request, options, cold_fallback=w is None,
                            refinements=TABLE_REFINEMENTS, warm_duals=warm_duals))
        results.append(judge(*found[-1]) if ordered else found[-1][3])
        if ordered and config.touch:
            results[-1], text = _touched(found[-1], results[-1], deadline, config.max_iter)
            starts[-1] += f" ({text})" if text else ""
        note(evidence_text(candidate, results[-1], starts[-1]))
    if not ordered:
        order = sorted((i for i, f in enumerate(found) if f is not None),
                       key=lambda i: (not found[i][3].success, found[i][3].cost))
        for i in order:
            results[i] = judge(*found[i])
            if results[i].status == "solved":
                break
    judged = [r for r in results if isinstance(r, Gait)]
    return best_gait(judged), results, starts, carried


def _touched(found: tuple, gait: Gait, deadline: float, max_iter: int) -> tuple[Gait, str]:
    """(``gait`` or its touch retry, what the retry gave): the retry (``touch.touch_retry``,
    capped at what is left of the point's budget) only for a converged gait whose
    transcription fails the judge, kept when it is solved ('' when not tried)."""
    if gait.status == "solved" or not gait.solution.success or gait.transcription_error <= TRANSCRIPTION_TOL:
        return gait, ""
    left = deadline - time.perf_counter()
    retried = touch_retry(*found, SolverOptions(max_iter=max_iter, extra={"max_wall_time": left})) if left > 1 else None
    if retried is None:
        return gait, "touch retry: " + ("no graze of a free knee limit" if left > 1 else "no time left")
    retry = judge(found[0], found[1], *retried)
    text = (f"touch retry: {retry.status}, transcription error {retry.transcription_error:.2e} "
            f"(without: {gait.transcription_error:.2e}), IPOPT {retry.solution.status}")
    return (retry if retry.status == "solved" else gait), text


def _converted_start(config: TableConfig, candidate: GaitRequest, iterates: list):
    """(point, iterate, its sequence) for ``candidate`` from the first other knee
    sequence's iterate in the neighbour's payload, re-cut into ``candidate``'s phases
    (``walkers.resequenced_guess``), or None (no such iterate, or one on a refined mesh)."""
    for k, other in enumerate(config.walker.candidates(config.knee_sequence)):
        if other == candidate.knee_sequence or k >= len(iterates) or iterates[k] is None:
            continue
        source_point, w = iterates[k]
        source_request = dataclasses.replace(point_request(config, source_point), knee_sequence=other)
        model = source_request.build_model()
        source = step_problem(source_request, model, source_request.intervals)
        layout = step_layout(source)
        if w.size != layout.size:
            continue
        target_request = dataclasses.replace(source_request, knee_sequence=candidate.knee_sequence)
        target = step_problem(target_request, model, target_request.intervals)
        guess = resequenced_guess(source, layout.unpack(w), target, candidate.knee_sequence)
        return source_point, step_layout(target).pack(guess), other
    return None


def build_nlps(config: TableConfig, point: dict) -> None:
    """Build (once per process, ``strategy.cached_solver``) the NLP and exact derivatives of
    each knee sequence the point's search may solve, before the point's budget starts: one
    build is 4-5 s on an idle machine but took 55-69 s of wall time at load 9-10, which used
    up a candidate's 60-s share before IPOPT's first iteration (``bench.gaits_failures_build``:
    the "0 iterations, IPOPT Maximum_WallTime_Exceeded" of 81 candidate searches in the
    committed KW table's failed rows)."""
    for candidate in candidate_requests(point_request(config, point)):
        if config.only in (None, candidate.knee_sequence):
            cached_solver(candidate, candidate.intervals, SolverOptions())


def solve_point(config: TableConfig, point: dict, warm: np.ndarray | None, progress: str | None = None):
    """Top-level worker: solve one grid point (``search_point``, after ``build_nlps``: the
    budget and, with a journal, the scheduler's hard limit count from then); the row reports the
    best gait, lists every candidate as sequence:status:cost and, for the Kneed Walker,
    says in ``evidence`` which start each candidate got and what it gave. ``progress``: a
    journal file the same is noted in as the search goes (read if the worker is ended)."""
    build_nlps(config, point)
    if progress is not None:
        mark_started(progress)
    gait, results, starts, carried = search_point(config, point, warm,
                                                  None if progress is None else journal_writer(progress))
    request = point_request(config, point)
    row = gait_row(gait, request.build_model())
    if config.walker.has_knees:
        candidates = candidate_requests(request)
        row["knee_sequence"] = gait.request.knee_sequence
        row["candidates"] = " ".join(candidate_text(c, r) for c, r in zip(candidates, results))
        row["evidence"] = " | ".join(evidence_text(c, r, s) for c, r, s in zip(candidates, results, starts))
    solutions = [None if r is None else (r.solution if isinstance(r, Gait) else r) for r in results]
    winner = next((k for k, r in enumerate(results) if isinstance(r, Gait) and r is gait), None)
    payload = pack_payload(point, solutions, carried, winner) if gait.status == "solved" else None
    return row, payload


def control_fields(walker: WalkerTask) -> tuple[str, ...]:
    """One column per control of the walker's model."""
    return tuple(f"control_{c}" for c in walker.build_model(0.0, {}).control_names)
