"""Finding a gait: the concrete searches behind a request (one per candidate knee
sequence with ``auto``), searched one after another or at once in fresh processes, each
judged, the best kept. This is the entry the CLIs and benchmarks use."""

from __future__ import annotations

import dataclasses
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Callable, Sequence

import numpy as np

from ocp.solve import SolverOptions
from problems.gaits.judge import TRANSCRIPTION_TOL, Gait, best_gait, judge
from problems.gaits.request import GaitRequest
from problems.gaits.strategy import MAX_REFINEMENTS, _spent, refine, search, with_deadline
from problems.gaits.touch import touch_retry


def find_gait(request: GaitRequest, warm: np.ndarray | None = None, warm_request: GaitRequest | None = None,
              options: SolverOptions = SolverOptions(), cold_fallback: bool = True, workers: int = 1,
              warm_duals: tuple[np.ndarray, np.ndarray] | None = None, fast_first: bool = False,
              touch: bool = False) -> Gait:
    """Search, verify and judge one gait (``search`` then ``judge``); with a knee-sequence
    setting (``auto``, ``thesis``) every candidate sequence (in up to ``workers``
    processes), keeping the best (``best_gait``: the cheapest solved for ``auto``, the
    first solved in the walker's order for ``thesis``). ``warm_duals``: the multipliers
    of ``warm``, ``fast_first``: try its warm solve on quickly built derivatives first
    (``strategy.search``). ``touch`` (opt-in): a converged gait whose transcription fails
    the judge because the exact flow strikes a knee limit mid-phase is re-solved with a
    touch of that limit there (``problems.gaits.touch``, within the same budget, before
    any mesh refinement: more intervals do not remove a graze) and the retry kept if it is
    solved; otherwise the search's mesh refinement follows as without it."""
    candidates = candidate_requests(request)
    if len(candidates) > 1:
        return best_gait(find_candidates(candidates, options, cold_fallback, workers, touch=touch),
                         request.walker.first_solved_wins(request.knee_sequence))
    options = with_deadline(options)
    found = search(request, warm, warm_request, options, cold_fallback, warm_duals=warm_duals, fast_first=fast_first,
                   **({"refinements": 0} if touch else {}))
    gait = judge(*found)
    if touch and gait.status == "failed" and gait.solution.success and not gait.transcription_error <= TRANSCRIPTION_TOL:
        retried = touch_retry(*found, options) if not _spent(options) else None
        if retried is not None and retried[1].success:
            touched = judge(found[0], found[1], *retried)
            print(f"  touch retry ({request.knee_sequence}, {request.speed_kmh} km/h, {request.step_length} m, "
                  f"{request.slope_deg} deg): {touched.status}, transcription error {touched.transcription_error:.2e} "
                  f"(without: {gait.transcription_error:.2e})", file=sys.stderr)
            if touched.status == "solved":
                return touched
        # no graze (or the touch did not solve): the search's own mesh refinement, as without ``touch``
        gait = judge(*refine(*found, options, MAX_REFINEMENTS))
    return gait


def find_candidates(candidates: Sequence[GaitRequest], options: SolverOptions = SolverOptions(),
                    cold_fallback: bool = True, workers: int = 1,
                    on_done: Callable[[Gait], None] | None = None, touch: bool = False) -> list[Gait]:
    """``find_gait`` of each concrete request, in candidate order; with ``workers`` > 1 in
    that many fresh processes at once (each search is single-threaded, so on two cores the
    two knee sequences of ``auto`` take as long as the slower one). ``on_done`` is called
    with each gait as it finishes."""
    if workers <= 1 or len(candidates) == 1:
        gaits = []
        for candidate in candidates:
            gaits.append(find_gait(candidate, options=options, cold_fallback=cold_fallback, touch=touch))
            if on_done is not None:
                on_done(gaits[-1])
        return gaits
    gaits: list[Gait | None] = [None] * len(candidates)
    context = multiprocessing.get_context("spawn")  # no forked casadi state
    with ProcessPoolExecutor(max_workers=min(workers, len(candidates)), mp_context=context) as pool:
        futures = {pool.submit(find_gait, c, options=options, cold_fallback=cold_fallback, touch=touch): k
                   for k, c in enumerate(candidates)}
        for future in as_completed(futures):
            gaits[futures[future]] = future.result()
            if on_done is not None:
                on_done(gaits[futures[future]])
    return gaits


def candidate_requests(request: GaitRequest) -> tuple[GaitRequest, ...]:
    """The concrete searches behind ``request``: one per knee sequence for a Kneed Walker
    with a knee-sequence setting (``auto``, ``thesis``), else ``request`` itself."""
    sequences = request.walker.candidates(request.knee_sequence)
    if sequences == (request.knee_sequence,):
        return (request,)
    return tuple(dataclasses.replace(request, knee_sequence=s) for s in sequences)
