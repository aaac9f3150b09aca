"""The swing knee locking only after the legs pass (issue 16 items 1 and 5), side by side
with the table's NLP on the solved gaits ``bench.gaits_scuff`` sampled.

strike-release optima lock the swing knee straight BEFORE the legs pass, so both legs are
straight as they pass and the swing foot is on the ground there (``bench.gaits_scuff``):
a graze of the heel-strike guard, where the stride map is discontinuous. The option
``ocp.hybrid.StepProblem.swing_strike_ahead`` = d makes the swing-knee strike (a phase
boundary) happen with the swing foot >= d m ahead of the stance foot.

Per point (its stored optimum, iterate and multipliers, ``results/gaits/kneed/table.warm``;
the option's new row gets multiplier 0) both NLPs are solved warm, slope-parametric,
exact derivatives, a wall-time cap per solve, and each converged solution is judged
(``problems.gaits.judge``: transcription's re-simulation error, exact orbit, sensitivity
Floquet multipliers). Measured on the judged orbit: cost, swing-foot clearance (m)
within ``PASS_M`` of the legs' passing at the collocation points and on the exact step,
when the swing knee strikes vs when the legs pass (s) and its bend then (deg), how many
of the 2 n exact steps from the orbit's first state moved by +-1e-6 end differently or
scuff (``bench.gaits_scuff.perturbations``), and the max |Floquet multiplier| by a second
method: central differences of the exact stride map (steps 1e-6 and 1e-4, the held-limit
subspace), with its relative distance to the sensitivity Jacobian.

With ``--recut`` the option starts from the table optimum re-cut instead (:func:`recut`:
strike after the passing, swing knee bent in between). A converged solve whose
transcription misses the 1e-4 gate by at most 1e-2 is refined once (1.5x intervals).

``python -m bench.gaits_passing [--slope DEG ...] [--per-slope N] [--ahead M] [--clearance M]
[--recut] [--cap S]`` merges its rows into
results/bench/gaits_passing.json and rewrites gaits_passing.md. Speeds km/h, lengths m,
slopes deg, times s.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from bench.gaits_exact import table_row
from bench.gaits_scuff import PASS_M, clearance, passing, perturbations
from ocp.hybrid import build_step_nlp
from ocp.nlp_derivatives import exact_derivatives
from ocp.resample import resample_guess
from ocp.solve import SolverOptions
from ocp.stride import NoHeelStrike, floquet_multipliers, held_limit_rows, stride_jacobian
from problems.common.atomic import atomic_path
from problems.gaits.judge import TRANSCRIPTION_TOL, judge
from problems.gaits.stability import KNEED_JOINTS, KNEED_TO_JOINTS, Mode, pre_impact_vector, stride_modes
from problems.gaits.step import step_problem
from problems.gaits.swing_lock import resequenced
from problems.gaits.walkers import stacked
from problems.gaits.stored import read_table, stored_duals, stored_iterate, table_config
from problems.gaits.strategy import REFINE_FACTOR, WARM_OPTIONS, CappedSolver, nlp_parameters

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "results" / "gaits" / "kneed" / "table.csv"
SAMPLE = ROOT / "results" / "bench" / "gaits_scuff.json"
AHEAD_M = 0.03
"""Default least distance (m) of the swing foot ahead of the stance foot at the swing-knee strike."""
STRIKE_KIND = "swing-knee strike after the legs pass"
FD_STEPS = (1e-6, 1e-4)
PASSING_CLEARANCE_M = 0.001
"""Default least swing-foot clearance (m) within ``--ahead`` of the stance foot."""
RECUT_EXTRA_M = 0.06
"""How much further ahead (m) than ``--ahead`` the re-cut start puts the swing-knee strike."""
RECUT_BEND_RAD = 0.4
"""Swing-knee bend (rad) the re-cut start adds between the old and the new strike."""
RECUT_RAMP = 0.2
REFINE_UP_TO = 1e-2
"""A converged solve whose transcription re-simulates with an error in (1e-4, this] is
refined once (the table's search refines the same way)."""


def _duals(duals, kinds: list[str], base_rows: int):
    """The table optimum's multipliers on the option's NLP: 0 on its extra rows."""
    if duals is None:
        return None
    extra = [i for i, kind in enumerate(kinds) if kind == STRIKE_KIND]
    if len(kinds) - len(extra) != base_rows or duals[0].shape != (base_rows,):
        return None
    return np.insert(duals[0], [i - n for n, i in enumerate(extra)], 0.0), duals[1]


def second_floquet(model, x0: np.ndarray, p: np.ndarray, period: float) -> dict:
    """Max |multiplier| by central differences (steps ``FD_STEPS``) in the held-limit
    subspace, and each Jacobian's relative (Frobenius) distance to the sensitivity one;
    the dominant (sensitivity) mode's joint shares just before heel strike
    (``problems.gaits.stability``: stance knee, torso, ...)."""
    rows = held_limit_rows(model, x0)
    horizon = dict(t_max=3 * period + 1.0)
    out: dict = {}
    try:
        exact = stride_jacobian(model, x0, p, constraints=rows, method="sensitivity", **horizon)
        out["floquet_sensitivity"] = float(np.max(np.abs(floquet_multipliers(exact))))
        dominant = stride_modes(model, x0, p, method="sensitivity", **horizon)[0]
        before = Mode(dominant.multiplier, pre_impact_vector(model, x0, p, dominant, **horizon))
        out["dominant_pre_impact_shares"] = dict(zip(KNEED_JOINTS, before.joint_shares(KNEED_TO_JOINTS).round(4).tolist()))
        for step in FD_STEPS:
            jac = stride_jacobian(model, x0, p, step=step, constraints=rows, method="differences", **horizon)
            out[f"floquet_fd_{step:g}"] = float(np.max(np.abs(floquet_multipliers(jac))))
            out[f"fd_{step:g}_distance"] = float(np.linalg.norm(jac - exact) / np.linalg.norm(exact))
    except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
        out["floquet_reason"] = str(exc)
    return out


def measure(request, model, problem, solution, seconds: float) -> dict:
    """IPOPT outcome; for a converged solve the judge's numbers and the orbit's passing,
    clearance, perturbation and second-method Floquet numbers."""
    row = dict(status=solution.status, iterations=solution.iterations, solve_s=round(seconds, 2),
               cost=float(solution.cost))
    if not solution.success:
        return row
    gait = judge(request, model, problem, solution)
    row.update(verdict=gait.status, reason=gait.reason, transcription_error=gait.transcription_error,
               resim_error=gait.resim_error)
    if gait.resim is None:
        return row
    p = np.asarray(solution.values["P"]).ravel()
    row.update(x0=[float(v) for v in gait.x0], controls={k: float(v) for k, v in gait.controls.items()},
               period_s=float(gait.period))
    row.update(clearance_nodes_m=clearance(model, gait.states),
               clearance_exact_m=clearance(model, np.asarray(gait.resim.trajectory.states)),
               **passing(model, gait.resim.trajectory), **perturbations(model, gait.x0, p, gait.period))
    if gait.floquet.size:
        row["max_floquet_judge"] = float(np.max(np.abs(gait.floquet)))
        row.update(second_floquet(model, gait.x0, p, gait.period))
    return row


def _solver(built: dict, key, problem, options):
    """(problem, solver, kinds, build s or None) of ``key``, built once."""
    if key in built:
        return (*built[key], None)
    t0 = time.perf_counter()
    kinds: list[str] = []
    nlp = build_step_nlp(problem, kinds)
    built[key] = problem, CappedSolver(nlp, exact_derivatives(nlp), options), kinds
    return (*built[key], round(time.perf_counter() - t0, 2))


def _refined(request, model, problem, solution, built: dict, variant: str, cap: float, options) -> dict:
    """The converged ``solution`` re-solved once on ceil(1.5 n) intervals from its
    interpolation (``problems.gaits.strategy.refine``'s step), measured."""
    finer = dataclasses.replace(request, nodes=int(math.ceil(REFINE_FACTOR * problem.intervals)))
    fine = dataclasses.replace(step_problem(finer, model, finer.nodes), slope_parameter=True,
                               swing_strike_ahead=problem.swing_strike_ahead, passing_clearance=problem.passing_clearance)
    fine, solver, _, build_s = _solver(built, (request.knee_sequence, finer.nodes, variant), fine, options)
    guess = solver.nlp.layout.pack(resample_guess(problem, solution.values, fine))
    t0 = time.perf_counter()
    refined = solver.solve(guess, nlp_parameters(finer), cap)
    return dict(intervals=finer.nodes, build_s=build_s, **measure(finer, model, fine, refined, time.perf_counter() - t0))


def recut(problem, values: dict, model, ahead: float) -> dict:
    """The table optimum ``values`` re-cut as a start of the option's NLP ``problem`` (same
    phases): the swing-knee strike (end of phase 0) moved to the first point after it where
    the swing foot is ``ahead`` + ``RECUT_EXTRA_M`` m ahead, phase 1 shortened by as much
    (``problems.gaits.swing_lock.resequenced``: states interpolated in normalised time,
    knees put on their limits where held), the swing knee bent by ``RECUT_BEND_RAD``
    between the old and the new strike (ramped over ``RECUT_RAMP`` of that time at each end).
    Why that much: with the eccentric foot (e = 0.2 rad) a small swing-knee bend at
    mid-stance LOWERS the swing foot (its centre swings towards straight below the knee), so
    the foot clears the ground at the passing only with a bend > ~2 (phiS + e) ~ 0.23 rad."""
    t, X, _ = stacked(problem, values)
    total = t[-1]
    durations = [float(np.asarray(values[f"T{i}"]).squeeze()) for i in range(len(problem.phases))]
    old = durations[0] / total
    lead = np.asarray(model.heel_strike.map(X.shape[0])(X.T)[1]).ravel()
    after = np.flatnonzero((t / total > old) & (lead >= ahead + RECUT_EXTRA_M))
    new = float(t[after[0]] / total) if after.size else old
    fractions = [new, max(durations[1] / total - (new - old), 0.03)] + [d / total for d in durations[2:]]
    fractions = list(np.asarray(fractions) / np.sum(fractions))
    guess = resequenced(problem, values, problem, fractions)
    s = fractions[0] * problem.method.point_times(problem.phases[0].intervals)
    inside = (s > old) & (s < fractions[0])
    phase = (s[inside] - old) / max(fractions[0] - old, 1e-9)        # 0 at the old strike, 1 at the new
    guess["X0"][inside, 4] -= RECUT_BEND_RAD * np.clip(np.minimum(phase, 1 - phase) / RECUT_RAMP, 0.0, 1.0)
    return guess


def run(points, ahead: float, passing: float, cap: float, save, cut: bool = False) -> list[dict]:
    """Per sampled table point (km/h, m, deg) the table's NLP and the option's (``ahead``: swing_strike_ahead,
    ``passing``: passing_clearance, m) solved warm from the stored optimum (``cut``: the option from the re-cut
    start, ``recut``), each at most ``cap`` s, measured (``measure``) and refined when its transcription misses
    the gate by at most ``REFINE_UP_TO``; ``save(rows)`` after every solve. Returns the rows."""
    table = read_table(TABLE)
    options = SolverOptions(max_iter=500, extra=dict(WARM_OPTIONS))
    built: dict = {}
    rows: list[dict] = []
    option = {"swing_strike_ahead": ahead, "passing_clearance": passing}
    variants = (("table", {}), (f"strike ahead {ahead:g} m" + (f", clearance {passing:g} m" if passing else "")
                                + (" (re-cut start)" if cut else ""), option))
    for point in points:
        k = table_row(table, point)
        config = table_config(table, "kneed", k)
        found = stored_iterate(TABLE.with_suffix(".warm"), table, k, config)
        if found is None:
            continue
        request, iterate = found
        duals = stored_duals(TABLE.with_suffix(".warm"), table, k, config).get(request.knee_sequence)
        model = request.build_model()
        for variant, changes in variants:
            key = (request.knee_sequence, request.nodes, variant)
            row = dict(point=list(point), sequence=request.knee_sequence, intervals=request.nodes, variant=variant)
            problem = dataclasses.replace(step_problem(request, model, request.intervals), slope_parameter=True,
                                          **changes)
            problem, solver, kinds, row["build_s"] = _solver(built, key, problem, options)
            start = duals if not changes else _duals(duals, kinds, len(kinds) - kinds.count(STRIKE_KIND))
            guess = iterate
            if changes and cut:
                layout = solver.nlp.layout
                guess, start = layout.pack(recut(problem, layout.unpack(iterate), model, ahead)), None
            t0 = time.perf_counter()
            solution = solver.solve(guess, nlp_parameters(request), cap, start)
            row.update(measure(request, model, problem, solution, time.perf_counter() - t0))
            if solution.success and TRANSCRIPTION_TOL < row["transcription_error"] <= REFINE_UP_TO:
                row["refined"] = _refined(request, model, problem, solution, built, variant, cap, options)
            row["wall_s"] = round(time.perf_counter() - t0, 2)
            rows.append(row)
            print(json.dumps(row, default=float), file=sys.stderr, flush=True)
            save(rows)
    return rows


def _g(value, spec: str = ".3g") -> str:
    """``value`` formatted with ``spec``; '-' for None or NaN."""
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def _shares(row: dict) -> str:
    """The dominant pre-impact mode's shares (%) of stance knee / hip / torso, or '-'."""
    shares = row.get("dominant_pre_impact_shares")
    if not shares:
        return "-"
    return " / ".join(f"{100 * shares[k]:.0f}" for k in (KNEED_JOINTS[2], KNEED_JOINTS[3], KNEED_JOINTS[0]))


def markdown(rows: list[dict], commands: list[dict]) -> str:
    """The report of ``rows`` (``run``'s, merged over ``commands``: each its command line, load average and
    whether its code refined, ``refine``; a command without the key is one of the code before refinement):
    one line per solve (and refinement), then the totals per variant."""
    lines = ["# Swing knee locking after the legs pass vs the table's NLP", "",
             "Commands (see `bench/gaits_passing.py`; load averages beside, the machine shared):", ""]
    lines += [f"- `{c['command']}` (load {c['loadavg'][0]:.1f}" + ("" if c.get("refine") else "; no refinement") + ")"
              for c in commands]
    lines += ["", f"Clearance: least swing-foot height (m) within {PASS_M * 100:g} cm of the legs' passing. "
              "Perturbed: of the 2 n exact steps from the orbit's first state moved by +-1e-6, those ending "
              "differently (scuffs: step < 5 cm). Floquet: max |multiplier| by the judge's integrator "
              "sensitivities and by central differences (step 1e-6, 1e-4; relative distance to the "
              "sensitivity Jacobian).", "",
             "| km/h, m, deg | variant | IPOPT, its, s | cost | verdict | transcription err | clearance nodes / exact (m) "
             "| swing strike / pass (s) | swing knee at pass (deg) | perturbed changed / scuffs | Floquet sens / fd 1e-6 / fd 1e-4 "
             "| fd 1e-6 distance | dominant mode before heel strike: stance knee / hip / torso (%) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    shown = [r for row in rows for r in ([row] + ([{**row, **row["refined"], "variant": row["variant"] + " (refined)"}]
                                                 if "refined" in row else []))]
    for r in shown:
        v, m, d = r["point"]
        lines.append(
            f"| {v:g}, {m:g}, {d:g} | {r['variant']} | {r['status']}, {r['iterations']}, {r['solve_s']:g} | "
            f"{_g(r['cost'], '.5g')} | {r.get('verdict', '-')} | {_g(r.get('transcription_error'), '.2e')} | "
            f"{_g(r.get('clearance_nodes_m'), '.2e')} / {_g(r.get('clearance_exact_m'), '.2e')} | "
            f"{_g(r.get('swing_knee_strike_s'), '.4f')} / {_g(r.get('passing_s'), '.4f')} | "
            f"{_g(r.get('swing_knee_deg'), '.2f')} | {r.get('changed', '-')} of {r.get('strides', '-')} / "
            f"{r.get('scuffs', '-')} | {_g(r.get('floquet_sensitivity'))} / {_g(r.get('floquet_fd_1e-06'))} / "
            f"{_g(r.get('floquet_fd_0.0001'))} | {_g(r.get('fd_1e-06_distance'), '.2e')} | {_shares(r)} |")
    lines += ["", "## Totals per variant", "",
              "| variant | points | converged | solved | median cost ratio to table (both solved) | "
              "gaits with a changed perturbed step | with a scuff | max Floquet < 1 (sensitivity) | "
              "fd 1e-6 within 1e-3 of sensitivity |", "|---|---|---|---|---|---|---|---|---|"]
    refining = [c.get("refine", False) for c in commands]
    lines.insert(-2, ("A converged solve whose transcription error is in (1e-4, 1e-2] is refined once to 1.5x the "
                      "intervals (its '(refined)' line)" + ("" if all(refining) else " by the commands not marked "
                                                         "'no refinement'") + "; the totals count the final solve.")
                     if any(refining) else "No solve was refined (the code of these commands had no refinement).")
    lines.insert(-2, "")
    rows = [{**r, **r["refined"]} if "refined" in r else r for r in rows]
    table = {tuple(r["point"]): r for r in rows if r["variant"] == "table"}
    for variant in dict.fromkeys(r["variant"] for r in rows):
        part = [r for r in rows if r["variant"] == variant]
        solved = [r for r in part if r.get("verdict") == "solved"]
        ratios = [r["cost"] / table[tuple(r["point"])]["cost"] for r in solved
                  if table.get(tuple(r["point"]), {}).get("verdict") == "solved"]
        lines.append(f"| {variant} | {len(part)} | {sum(r['status'] in ('Solve_Succeeded', 'Solved_To_Acceptable_Level') for r in part)} "
                     f"| {len(solved)} | {_g(float(np.median(ratios)) if ratios else None, '.4g')} | "
                     f"{sum(r.get('changed', 0) > 0 for r in solved)} | {sum(r.get('scuffs', 0) > 0 for r in solved)} | "
                     f"{sum(r.get('floquet_sensitivity', math.inf) < 1 for r in solved)} | "
                     f"{sum(r.get('fd_1e-06_distance', math.inf) < 1e-3 for r in solved)} |")
    return "\n".join(lines) + "\n"


def _points(slopes: list[float] | None, per_slope: int | None = None) -> list[tuple[float, float, float]]:
    sample = [tuple(r["point"]) for r in json.loads(SAMPLE.read_text())["rows"]]
    points = []
    for slope in dict.fromkeys(p[2] for p in sample):
        part = [p for p in sample if p[2] == slope and (slopes is None or slope in slopes)]
        points += part[::max(1, len(part) // per_slope)][:per_slope] if per_slope else part
    return points


def main(argv=None) -> int:
    """The command line (module docstring): run the sample's points into ``--out`` (.json and .md, merged)."""
    p = argparse.ArgumentParser(prog="python -m bench.gaits_passing", description=__doc__.split("\n\n")[0])
    p.add_argument("--slope", type=float, action="append", help="only the sample's points at this slope (deg; repeatable)")
    p.add_argument("--limit", type=int, help="at most this many points")
    p.add_argument("--ahead", type=float, default=AHEAD_M, help=f"swing_strike_ahead (m, default {AHEAD_M:g})")
    p.add_argument("--clearance", type=float, default=PASSING_CLEARANCE_M,
                   help=f"passing_clearance (m, default {PASSING_CLEARANCE_M:g}; 0: none)")
    p.add_argument("--recut", action="store_true",
                   help="start the option from the table optimum re-cut: swing-knee strike after the passing (recut)")
    p.add_argument("--per-slope", type=int, help="at most this many of the sample's points per slope, spread")
    p.add_argument("--cap", type=float, default=60.0, help="wall-time cap of each IPOPT solve, s (default 60)")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "gaits_passing.json")
    args = p.parse_args(argv)
    if not (args.cap > 0 and args.ahead >= 0 and args.clearance >= 0) or min(args.limit or 1, args.per_slope or 1) < 1:
        print("error: --cap must be > 0, --ahead and --clearance >= 0, --limit and --per-slope >= 1", file=sys.stderr)
        return 2
    points = _points(args.slope, args.per_slope)[:args.limit]
    if not points:
        print("error: no sampled point at those slopes", file=sys.stderr)
        return 2
    old = json.loads(args.out.read_text()) if args.out.exists() else dict(commands=[], rows=[])
    commands = old["commands"] + [dict(command=" ".join(["python -m bench.gaits_passing", *(argv or sys.argv[1:])]),
                                       loadavg=os.getloadavg(), refine=True)]

    def save(rows: list[dict]) -> None:
        fresh = {(tuple(r["point"]), r["variant"]) for r in rows}
        merged = [r for r in old["rows"] if (tuple(r["point"]), r["variant"]) not in fresh] + rows
        merged.sort(key=lambda r: (r["point"][2], r["point"][0], r["point"][1], r["variant"] != "table"))
        with atomic_path(args.out) as tmp:
            Path(tmp).write_text(json.dumps(dict(commands=commands, rows=merged), indent=1, default=float) + "\n")
        with atomic_path(args.out.with_suffix(".md")) as tmp:
            Path(tmp).write_text(markdown(merged, commands))

    run(points, args.ahead, args.clearance, args.cap, save, args.recut)
    return 0


if __name__ == "__main__":
    sys.exit(main())
