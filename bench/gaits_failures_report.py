"""The report of ``bench.gaits_failures``: where each traced point's time went, and
early-stop rules for IPOPT solves evaluated on every traced solve.

A rule looks at one solve's per-iteration trace and names the iteration at which it
would stop it (or none). It is *admissible* only if it stops none of the solves that
converged to a gait the judge passed ("kept" solves: every converged solve whose judged
gait was solved; with the same knee sequence, the judge event follows its search); what
it saves is the IPOPT wall time after its stop on the solves it stops (rules on IPOPT's
log count iterations, the clock counts callback calls, one more per restoration-phase
boundary: their savings are approximate).
"""

from __future__ import annotations

import ast
import math
from collections import defaultdict
from typing import Callable

import numpy as np


def _restoration_after(count: int) -> Callable[[dict], int | None]:
    """Stop at the ``count``-th iteration spent in IPOPT's restoration phase."""
    def rule(solve):
        seen = 0
        for i, r in enumerate(solve.get("restoration", [])):
            seen += bool(r)
            if seen >= count:
                return i
        return None
    rule.__doc__ = f"restoration iterations >= {count}"
    return rule


def _restoration_run(count: int) -> Callable[[dict], int | None]:
    """Stop at the ``count``-th successive iteration of one restoration phase (what IPOPT's
    own option ``max_resto_iter`` counts)."""
    def rule(solve):
        run = 0
        for i, r in enumerate(solve.get("restoration", [])):
            run = run + 1 if r else 0
            if run >= count:
                return i
        return None
    rule.__doc__ = f"successive restoration iterations >= {count} (max_resto_iter)"
    return rule


def _restoration_phases(count: int) -> Callable[[dict], int | None]:
    """Stop when IPOPT enters its restoration phase for the ``count``-th time (what an
    iteration callback can count: IPOPT calls it once more at each entry, with the
    iterate unchanged)."""
    def rule(solve):
        restoration, seen = solve.get("restoration", []), 0
        for i in range(1, len(restoration)):
            seen += bool(restoration[i] and not restoration[i - 1])
            if seen >= count:
                return i
        return None
    rule.__doc__ = f"restoration phase entered {count} times"
    return rule


def _watch(count: int) -> Callable[[dict], int | None]:
    """What ``ocp.restoration.RestorationWatch(max_entries=count)`` does, on the callback
    calls traced with repeated iterates (solves traced without them: None)."""
    def rule(solve):
        boundaries = solve.get("repeated_iterate", [])
        return boundaries[2 * count - 2] if len(boundaries) >= 2 * count - 1 else None
    rule.__doc__ = f"the watch: iterate repeated {2 * count - 1} times (phase {count} entered; traced solves only)"
    return rule


def _infeasible_at(iteration: int, level: float) -> Callable[[dict], int | None]:
    """Stop at ``iteration`` when inf_pr there (IPOPT's log) is still above ``level``."""
    def rule(solve):
        inf = solve.get("inf_pr", [])
        return iteration if len(inf) > iteration and inf[iteration] > level else None
    rule.__doc__ = f"inf_pr > {level:g} at iteration {iteration}"
    return rule


def _small_steps(window: int, alpha: float, first: int) -> Callable[[dict], int | None]:
    """Stop once ``window`` iterations in a row (from ``first`` on) took primal steps
    alpha_pr below ``alpha`` (the line search cutting every step: no progress)."""
    def rule(solve):
        run = 0
        for i, a in enumerate(solve.get("alpha_pr", [])):
            run = run + 1 if (a < alpha and i >= 1) else 0
            if run >= window and i >= first:
                return i
        return None
    rule.__doc__ = f"{window} iterations in a row with alpha_pr < {alpha:g} (from iteration {first})"
    return rule


RULES: tuple[Callable[[dict], int | None], ...] = (
    _restoration_after(1), _restoration_after(5), _restoration_after(20),
    _restoration_run(5), _restoration_run(10), _restoration_run(20), _restoration_run(40),
    _restoration_phases(2), _restoration_phases(3), _restoration_phases(4), _restoration_phases(6),
    _restoration_phases(9), _watch(4), _watch(6), _watch(9),
    _infeasible_at(30, 1e-2), _infeasible_at(50, 1e-3), _infeasible_at(100, 1e-4), _infeasible_at(100, 1e-6),
    _small_steps(10, 1e-2, 20), _small_steps(20, 1e-2, 40), _small_steps(30, 1e-3, 50),
)


def solves_with_verdicts(rows: list[dict]) -> list[tuple[dict, dict, str]]:
    """(point record, solve event, verdict) for every traced solve: 'kept' if it converged
    and belongs to a search (warm solve, continuation steps, cold start, solve at a
    converted iterate's source) whose judged gait was solved, so that stopping it would
    lose that gait; 'converged-failed' (converged, the gait judged after it failed or was
    never judged), 'failed' (IPOPT did not converge)."""
    found = []
    for row in rows:
        events = row.get("events", [])
        for k, event in enumerate(events):
            if event["kind"] != "solve" or event["status"] == "NonIpopt_Exception_Thrown":  # cut by an interrupt
                continue
            verdict = "failed"
            if event["success"]:
                verdict = "converged-failed"
                judged = [e for e in events[k + 1:] if e["kind"] == "judge" and e["sequence"] == event["sequence"]]
                if judged and judged[0]["status"] == "solved":
                    verdict = "kept"
            found.append((row, event, verdict))
    return found


def _saved(solve: dict, stop: int) -> float:
    clock = solve.get("clock", [])
    return max(0.0, solve["wall_s"] - clock[stop]) if stop < len(clock) else 0.0


def rule_lines(rows: list[dict]) -> list[str]:
    solves = solves_with_verdicts(rows)
    kept = [s for _, s, v in solves if v == "kept"]
    lines = [f"{len(solves)} traced solves: {len(kept)} kept (converged, gait solved), "
             f"{sum(v == 'converged-failed' for *_, v in solves)} converged but not a gait, "
             f"{sum(v == 'failed' for *_, v in solves)} not converged; IPOPT time of the not-kept solves "
             f"{sum(s['wall_s'] for _, s, v in solves if v != 'kept'):.1f} s.", "",
             "| rule | kept solves it stops | converged, not gaits, it stops | other solves it stops | "
             "IPOPT s it saves | admissible |", "|---|---|---|---|---|---|"]
    converged = [s for _, s, v in solves if v == "converged-failed"]
    for rule in RULES:
        stops_kept = sum(rule(s) is not None for s in kept)
        stops_converged = sum(rule(s) is not None for s in converged)
        others = [(s, rule(s)) for _, s, v in solves if v != "kept"]
        stopped = [(s, i) for s, i in others if i is not None]
        saved = sum(_saved(s, i) for s, i in stopped)
        lines.append(f"| {rule.__doc__} | {stops_kept} of {len(kept)} | {stops_converged} of {len(converged)} | "
                     f"{len(stopped) - stops_converged} of {len(others) - len(converged)} | {saved:.1f} | "
                     f"{'yes' if stops_kept == 0 else 'no'} |")
    return lines


def point_lines(rows: list[dict]) -> list[str]:
    lines = ["| set | point km/h, m, deg | from | status | wall s | IPOPT s (solves) | by path | judge s "
             "(polish s) | NLP builds s | restoration its | other s |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        events = row.get("events", [])
        solves = [e for e in events if e["kind"] == "solve"]
        by_path: dict[str, float] = defaultdict(float)
        for e in solves:
            by_path[f"{e['sequence']} {e['path'].split('>')[-1] if e['path'] else '?'}"] += e["wall_s"]
        ipopt = sum(e["wall_s"] + e["build_s"] for e in solves)
        judge = sum(e["wall_s"] for e in events if e["kind"] == "judge")
        polish = sum(e["wall_s"] for e in events if e["kind"] == "judge polish")
        builds = sum(e["wall_s"] for e in events if e["kind"] == "build")
        restoration = sum(sum(e.get("restoration", [])) for e in solves)
        wall = row.get("wall_s", math.nan)
        status = row.get("status", "cut") if row.get("complete") else "cut (time limit)"
        lines.append(f"| {row['kind']} | {', '.join(f'{a:g}' for a in row['target'])} | "
                     f"{', '.join(f'{a:g}' for a in row['source'])} | {status} | {wall:.1f} | {ipopt:.1f} "
                     f"({len(solves)}) | " + "; ".join(f"{k} {v:.1f}" for k, v in by_path.items())
                     + f" | {judge:.1f} ({polish:.1f}) | {builds:.1f} | {restoration} | "
                       f"{wall - ipopt - judge - builds:.1f} |")
    return lines


def solve_lines(rows: list[dict]) -> list[str]:
    lines = ["| point | sequence | path | duals | IPOPT status | its | restoration its (first) | wall s | "
             "final inf_pr | verdict |", "|---|---|---|---|---|---|---|---|---|---|"]
    for row, s, verdict in solves_with_verdicts(rows):
        r = np.asarray(s.get("restoration", []), dtype=bool)
        first = int(np.argmax(r)) if r.any() else "-"
        inf = s.get("inf_pr", [])
        lines.append(f"| {row['kind']} {', '.join(f'{a:g}' for a in row['target'])} | {s['sequence']} | "
                     f"{s['path']} | {'yes' if s['with_duals'] else 'no'} | {s['status']} | {s['iterations']} | "
                     f"{int(r.sum())} ({first}) | {s['wall_s']:.1f} | {inf[-1] if inf else math.nan:.1e} | "
                     f"{verdict} |")
    return lines


def function_share_lines(rows: list[dict]) -> list[str]:
    """How much of IPOPT's wall time the NLP's function evaluations take (what compiled
    functions could at most save); the rest is IPOPT itself, mostly the MUMPS factorisations."""
    wall, spent = 0.0, defaultdict(float)
    for row in rows:
        for e in row.get("events", []):
            if e["kind"] == "solve" and "function_s" in e:
                wall += e["wall_s"]
                for name, seconds in e["function_s"].items():
                    spent[name] += seconds
    functions = sum(v for k, v in spent.items() if k != "callback_fun")
    if not wall:
        return []
    rest = functions - spent["nlp_hess_l"] - spent["nlp_jac_g"] - spent["nlp_g"]
    ipopt_share = 1 - (functions + spent["callback_fun"]) / wall
    return [f"IPOPT wall time of the traced solves: {wall:.0f} s, of which NLP function evaluations "
            f"{functions:.0f} s ({functions / wall:.0%}: Hessian {spent['nlp_hess_l']:.0f} s, constraint Jacobian "
            f"{spent['nlp_jac_g']:.0f} s, constraints {spent['nlp_g']:.0f} s, the rest {rest:.0f} s) "
            f"and the tracing callback {spent['callback_fun']:.0f} s; the other {ipopt_share:.0%} "
            "are IPOPT itself, mostly the MUMPS factorisations of the KKT system: compiled (code-generated) "
            "functions could save at most the function share."]


def markdown(rows: list[dict], before: list[dict] | None = None) -> str:
    """The report of ``rows``; with ``before`` (the same points traced with the code before
    a change) also the side-by-side comparison."""
    loads = [f"{r['loadavg_start'][0]:.1f}" for r in rows if "loadavg_start" in r]
    compared = [] if before is None else ["", "## Before and after, side by side", ""] + compare_lines(before, rows)
    return "\n".join(
        ["# Where failed KW table points spend their time; early-stop rules (issue 16 items 1, 3)", "",
         "`python -m bench.gaits_failures` (see its docstring). Per point: whole wall time, IPOPT (instance "
         "build + solves), judge (re-simulation, polish), NLP and derivative builds (first use of a structure in "
         "the process; a table worker pays them once), other (conversions, Python).", ""] + point_lines(rows)
        + ["", "## Every IPOPT solve", ""] + solve_lines(rows)
        + compared + ["", "## Where IPOPT's time goes", ""] + function_share_lines(rows)
        + ["", "## Projected table time", ""]
        + projection_lines(rows, None if before is None or _complete(rows, "from-neighbour") else before)
        + ["", "## Early-stop rules", "", __doc__.split("\n\n")[1].replace("\n", " "), ""] + rule_lines(rows)
        + ["", f"Load average at each point's start: {', '.join(loads)}."]) + "\n"


def _complete(rows: list[dict], kind: str) -> list[dict]:
    """The points of ``kind`` whose run ended by itself (not cut, no solve interrupted)."""
    return [r for r in rows if r["kind"] == kind and r.get("complete") and not r.get("interrupted")]


def compare_lines(before: list[dict], after: list[dict]) -> list[str]:
    """Per point traced with both code versions: wall and CPU seconds, IPOPT solves,
    status, side by side."""
    index = {(r["kind"], tuple(r["target"])): r for r in after}
    lines = ["| set | point km/h, m, deg | before: status, wall s, CPU s, solves, IPOPT its, polish s | after: status, "
             "wall s, CPU s, solves, IPOPT its, polish s | IPOPT its after / before |", "|---|---|---|---|---|"]
    for b in before:
        a = index.get((b["kind"], tuple(b["target"])))
        if a is None or not (a.get("complete") and b.get("complete")):
            continue
        cells, its = [], []
        for r in (b, a):
            solves = [e for e in r["events"] if e["kind"] == "solve"]
            its.append(sum(e["iterations"] for e in solves))
            polish = sum(e["wall_s"] for e in r["events"] if e["kind"] == "judge polish")
            cells.append(f"{r['status']}, {r['wall_s']:.1f}, {r.get('cpu_s', math.nan):.1f}, {len(solves)}, "
                         f"{its[-1]}, {polish:.1f}")
        ratio = its[1] / its[0] if its[0] else math.nan
        lines.append(f"| {b['kind']} | {', '.join(f'{v:g}' for v in b['target'])} | {cells[0]} | {cells[1]} | "
                     f"{ratio:.2f} |")
    pairs = [(b, index[(b["kind"], tuple(b["target"]))]) for b in before
             if (b["kind"], tuple(b["target"])) in index and b.get("complete")]
    if pairs:
        walls = [sum(r["wall_s"] for r in side) for side in zip(*pairs)]
        lines.append(f"\nSum over these {len(pairs)} points: {walls[0]:.0f} s wall before, {walls[1]:.0f} s after "
                     f"(ratio {walls[1] / walls[0]:.2f}; wall times under the machine's load, which differed: see the "
                     f"load averages; IPOPT iterations are load-free).")
    return lines


def projection(solved_sample: list[dict], failed_sample: list[dict], points: int = 270, workers: int = 2,
               key: str = "cpu_s") -> dict:
    """Projected wall time (s) of a full table of ``points`` from measured per-point seconds
    (``key``: CPU seconds, what a point costs on an idle core): the share of points that
    fail is that of the points started from a neighbour (``solved_sample``: points the
    committed table solved, started as a fresh table would start them), each failed point
    costs the mean of the measured failures ``failed_sample``, each solved one the mean of
    the solved; ``workers`` points at once."""
    solved = [r[key] for r in solved_sample if r["status"] == "solved" and key in r]
    failed = [r[key] for r in failed_sample if key in r]
    share = sum(r["status"] != "solved" for r in solved_sample) / max(1, len(solved_sample))
    mean_solved = float(np.mean(solved)) if solved else math.nan
    mean_failed = float(np.mean(failed)) if failed else math.nan
    total = points * (((1 - share) * mean_solved if share < 1 else 0.0) + (share * mean_failed if share > 0 else 0.0))
    return {"points": points, "workers": workers, "failed_share": share, "solved_n": len(solved),
            "failed_n": len(failed), "mean_solved_s": mean_solved, "median_solved_s": float(np.median(solved))
            if solved else math.nan, "mean_failed_s": mean_failed, "total_s": total, "wall_s": total / workers}


def projection_lines(rows: list[dict], neighbour_rows: list[dict] | None = None) -> list[str]:
    """The projection from the failures in ``rows`` and the neighbour-started points in
    ``neighbour_rows`` (default: ``rows``)."""
    lines = []
    for key, what in (("wall_s", "wall seconds measured in the heavy slot (under the machine's load)"),
                      ("cpu_s", "CPU seconds (an idle core)")):
        neighbour = _complete(rows if neighbour_rows is None else neighbour_rows, "from-neighbour")
        failures = [r for r in _complete(rows, "as-table") if r["status"] != "solved"]
        sample = neighbour + failures
        if not sample or any(key not in r for r in sample):
            both = [r for r in _complete(rows, "as-table") + _complete(rows, "from-neighbour")
                    + _complete(neighbour_rows or [], "from-neighbour") if "cpu_s" in r]
            if key == "cpu_s" and both and lines:
                ratio = sum(r["cpu_s"] for r in both) / sum(r["wall_s"] for r in both)
                wall = projection(neighbour, failures, key="wall_s")["wall_s"]
                lines.append(f"CPU seconds were measured on {len(both)} of the traced points only: there CPU / wall = "
                             f"{ratio:.2f}, so on idle cores (no other load, 2 workers) the table would take about "
                             f"{wall * ratio / 60:.0f} min (target 20 min: {'met' if wall * ratio <= 1200 else 'not met'}).")
            else:
                lines.append(f"(no projection from {what}: not measured on every point)")
            continue
        p = projection(neighbour, failures, key=key)
        lines.append(
            f"From the {what}: {p['failed_share']:.0%} of the {len(neighbour)} points started "
            f"from a neighbour failed; a solved point costs {p['mean_solved_s']:.1f} s (mean of {p['solved_n']}, "
            f"median {p['median_solved_s']:.1f}), a failed one {p['mean_failed_s']:.1f} s (mean of the "
            f"{p['failed_n']} failed table points started as the table started them): a full KW table of {p['points']} points is {p['total_s'] / 60:.0f} min of compute, "
            f"{p['wall_s'] / 60:.0f} min wall on {p['workers']} workers (target 20 min: "
            f"{'met' if p['wall_s'] <= 1200 else 'not met'}).")
    return lines


def _events(row: dict) -> list[dict]:
    events = row.get("events", [])
    return ast.literal_eval(events) if isinstance(events, str) else events


def without_sequence(row: dict, sequence: str) -> tuple[float, float]:
    """(seconds of ``row`` without its NLP builds, seconds of its ``sequence`` searches and
    judging without their builds): what the point costs a table worker that has built its
    NLPs already, and what skipping that knee sequence there would save."""
    events = _events(row)
    builds = sum(e["wall_s"] for e in events if e["kind"] == "build")
    own = [e for e in events if e.get("sequence") == sequence]
    saved = sum(e["wall_s"] for e in own if e["kind"] in ("search", "judge")) \
        - sum(e["wall_s"] for e in own if e["kind"] == "build")
    return row["wall_s"] - builds, saved


def cold_seconds(row: dict, sequence: str) -> float:
    """Seconds of ``row``'s cold-start IPOPT solves of ``sequence`` (the fallback after its
    warm start failed)."""
    return sum(e["wall_s"] for e in _events(row)
               if e["kind"] == "solve" and e.get("sequence") == sequence and "_cold_solve" in e.get("path", ""))


def skip_lines(rows: list[dict], neighbour_rows: list[dict], sequence: str = "bent-contact") -> list[str]:
    """The projected table as now, without the cold fallback of ``sequence``, and without
    trying ``sequence`` at all, on the points that fail (issue 16 item 3's cheapest
    levers), from the traced failures ``rows`` (as the table started them) and the
    neighbour-started points ``neighbour_rows`` (failure share, solved point cost),
    builds excluded (a worker pays them once per NLP)."""
    neighbour = _complete(neighbour_rows, "from-neighbour")
    failures = [r for r in _complete(rows, "as-table") if r["status"] != "solved"]
    solved = [without_sequence(r, sequence)[0] for r in neighbour if r["status"] == "solved"]
    if not failures or not solved:
        return ["(no skip projection: no traced failures or solved points)"]
    split = [without_sequence(r, sequence) for r in failures]
    solved_by_it = sum(r["status"] == "solved" and r.get("knee_sequence") == sequence for r in rows + neighbour)
    share = sum(r["status"] != "solved" for r in neighbour) / len(neighbour)
    timed = [r for r in failures + neighbour if "cpu_s" in r]
    ratio = sum(r["cpu_s"] for r in timed) / sum(r["wall_s"] for r in timed) if timed else math.nan
    lines = []
    cold = [cold_seconds(r, sequence) for r in failures]
    for label, failed in (("as now", [s for s, _ in split]),
                          (f"no cold {sequence} fallback", [s - c for (s, _), c in zip(split, cold)]),
                          (f"{sequence} not tried on failing points", [s - b for s, b in split])):
        total = 270 * ((1 - share) * float(np.mean(solved)) + share * float(np.mean(failed)))
        idle = total / 2 * ratio
        lines.append(f"- {label}: failed point {np.mean(failed):.1f} s (mean of {len(failed)}), solved point "
                     f"{np.mean(solved):.1f} s (mean of {len(solved)}), {share:.0%} failing: 270 points = "
                     f"{total / 60:.0f} min of compute, {total / 120:.0f} min wall on 2 workers under the load "
                     f"measured, ~{idle / 60:.0f} min on idle cores (target 20 min: "
                     f"{'met' if idle <= 1200 else 'not met'})")
    lines.append(f"- builds excluded (a worker pays them once per NLP); idle = wall x CPU/wall {ratio:.2f}, the "
                 f"ratio on the {len(timed)} points whose CPU time was measured")
    judged = [r for r in neighbour if r["status"] == "solved"]
    judge_s = sum(e["wall_s"] for r in judged for e in _events(r) if e["kind"] == "judge")
    lines.append(f"- a cheaper judge could save at most its share of the solved points' time: "
                 f"{judge_s / sum(solved):.0%} ({judge_s:.1f} of {sum(solved):.1f} s on {len(judged)} points; the rest "
                 f"is IPOPT)")
    saved = sum(b for _, b in split) / sum(s for s, _ in split)
    lines.append(f"- {sequence} searches and judging are {saved:.0%} of the traced failed points' time "
                 f"(builds excluded); {sequence} solved {solved_by_it} of the traced points")
    return lines
