"""Where the Kneed Walker's gait families end along the speed on a fixed slope, and what
binds there (issue 16 item 2: the 4.5-7 km/h cluster of the +4.3 deg column, and the
3-3.5 km/h cluster downhill).

One chain per ``CHAINS`` entry (slope and step length): from the committed table's
fastest solved +4.3 deg gait of that step length (strike-release, the thesis family), or
its slowest solved downhill gait (its knee sequence), with the stored optimum and
multipliers, the same NLP (Radau-5 on the seed's mesh: the table's 54 intervals, or a refined row's) is solved at speeds
rising by ``STEP_KMH`` up to 7 km/h (uphill) or falling to 3 km/h (downhill; ``BACK``: falling
from a +4.3 deg gait the table's ladder stage solved to a point its ladder missed), each solve
warm from the last converged step's optimum and
multipliers (``problems.gaits.strategy.cached_solver``: speed, step length and slope are
NLP parameters), at most ``MAX_ITER`` IPOPT iterations and ``CAP_S`` s. A step that does
not converge is halved once (``problems.gaits.slope_reach.ladder_next``: midway between
it and the last converged speed), then the chain ends, so "highest converged" is where
this warm NLP family ends (or the chain's top). A converged step is judged by the table's gates (``judge``: IPOPT
converged, the transcription's own first state re-simulates within 1e-4, targets within
1e-3); one that fails only the transcription gate by less than ``REFINE_BELOW`` is searched
again by the package's own search from it (``find_gait``: its mesh refinement).

Per step: IPOPT status, iterations, wall time, cost; the controls on a bound with their
bound multipliers (``bench.gaits_uphill._binding``: the cost's sensitivity to the bound,
N m/rad per kg for stiffnesses, N m s/rad per kg for dampers); the constraint kinds with
the largest inequality multipliers (a converged step) or the largest violations (one that
did not converge); and the energy budget of the transcribed step
(``bench.gaits_energy.transcription_audit``, J/kg per step, positive: put in): the climb
M g sin(slope) x step, the heel-strike collision, the toe-off impulse, the torso element
(spring + damper, reacted at the stance hip, so not conservative) and the stance knee.

``python -m bench.gaits_reach [--part KEY ...] [--max-seconds S] [--refine-below E]`` writes
results/bench/gaits_reach.json (after every step, atomically; parts already there are
kept, a part is re-run whole) and results/bench/gaits_reach.md. Wall times are of a shared
machine (see the load average per part).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from bench.gaits_energy import transcription_audit
from bench.gaits_deep_refine import refined_row
from bench.gaits_uphill import REFINE_BELOW, TABLE, _binding, _request, _seed_duals
from ocp.hybrid import step_layout
from ocp.solve import SolverOptions
from problems.common.atomic import atomic_path
from problems.gaits.judge import judge
from problems.gaits.slope_reach import ladder_next
from problems.gaits.stored import read_table, stored_iterate, table_config
from problems.gaits.strategy import WARM_OPTIONS, cached_solver, nlp_parameters

STEP_KMH = 0.5
MAX_ITER = 300
CAP_S = 150.0
UP = {0.5: 5.0, 0.6: 4.0, 0.7: 3.5, 0.8: 3.5, 0.9: 4.0, 1.0: 3.5}
"""Step length (m) -> speed (km/h) of the committed table's fastest solved +4.3 deg gait
(all strike-release)."""
DOWN = {(-4.3, 0.5): (4.0, "strike-release"), (-4.3, 0.6): (4.0, "strike-release"), (-4.3, 0.7): (4.0, "strike-release"),
        (-4.3, 0.8): (4.0, "bent-contact"), (-4.3, 0.9): (6.5, "strike-release"),
        (-2.15, 0.5): (3.5, "strike-release"), (-2.15, 0.6): (3.5, "strike-release"),
        (-2.15, 0.7): (3.5, "strike-release"), (-2.15, 0.8): (4.0, "strike-release"), (-2.15, 0.9): (4.5, "strike-release"),
        (-2.15, 1.0): (5.5, "bent-contact")}
"""(slope deg, step length m) -> (speed km/h, knee sequence) of the committed table's
slowest solved gait there whose stored optimum is of the plain step NLP (the slow downhill
cluster's failures are at 3-3.5 km/h). The slowest solved rows at -4.3 deg 0.9 m (4 km/h)
and -2.15 deg 0.8 / 0.9 m (3.5 km/h) are touch retries (``bent-contact+touch``: another NLP
layout, ``problems.gaits.touch``), so those chains start at the next slowest plain row
(6.5, 4 and 4.5 km/h, strike-release) and pass the touched row on the way down; at -2.15 deg
1.0 m the slowest plain row is 5.5 km/h (bent-contact)."""
BACK = {(4.3, 0.7): (5.0, 4.5), (4.3, 1.0): (5.0, 4.0)}
"""(slope deg, step length m) -> (seed, last speed km/h): chains down in speed from a +4.3 deg
gait the table solved in session 13's ladder stage (5 km/h 0.7 m on 122 intervals, 1.0 m
on 81) to the cluster points whose ladders ended in the passing scuff (4.5 km/h 0.7 m,
4 km/h 1.0 m)."""
CHAINS = {**{f"{m:g}": (4.3, m, v, "strike-release", 7.0) for m, v in UP.items()},
          **{f"{d:g}_{m:g}": (d, m, v, sequence, 3.0) for (d, m), (v, sequence) in DOWN.items()},
          **{f"{d:g}_{m:g}": (d, m, v, "strike-release", last) for (d, m), (v, last) in BACK.items()}}
"""Part key -> (slope deg, step length m, seed speed km/h, knee sequence, last speed km/h);
uphill keys are the step length (the first run's), the others SLOPE_STEP."""
ENERGY_TERMS = ("climb", "collision", "impulse", "torso", "stance_knee", "swing_knee")


def energy(request, problem, solution) -> dict[str, float]:
    """The transcribed step's energy budget (J/kg per step): ``ENERGY_TERMS`` and the
    balance's residual (quadrature and defect error)."""
    model = request.build_model()
    audit = transcription_audit(model, problem, step_layout(problem).unpack(solution.w))
    t = audit["totals"]
    return dict(climb=audit["climb"], collision=audit["collision"], impulse=audit["impulse"],
                torso=t["torso_spring"] + t["torso_damper"], stance_knee=t["stance_knee_spring"] + t["stance_knee_damper"]
                + audit["limit_strikes"], swing_knee=t["swing_knee_spring"] + t["swing_knee_damper"],
                residual=audit["residual"])


def lowest_swing_foot(model, problem, solution) -> dict[str, float]:
    """The transcription's lowest interior swing-foot point: its height above the ground
    (m) and how far ahead of the stance foot it is (m, the heel-strike guard's arming
    distance), and the time of that node as a fraction of the step."""
    values = step_layout(problem).unpack(solution.w)
    X = np.vstack([values[f"X{i}"] for i in range(len(problem.phases))])[1:-1]
    height, ahead = (np.asarray(v).ravel() for v in model.heel_strike.map(X.shape[0])(X.T))
    k = int(np.argmin(height))
    return dict(height_m=float(height[k]), ahead_m=float(ahead[k]), node_fraction=(k + 1) / (X.shape[0] + 1))


def verdict(request, problem, solution) -> dict[str, Any]:
    """The table's judge on a converged step: status, reason, transcription and
    re-simulation errors, re-simulated step (m), max |Floquet multiplier|, and the
    transcription's lowest swing-foot point (``lowest_swing_foot``): a scuff (re-simulated
    step ~0) whose lowest point is on the ground level with the stance foot is the legs'
    passing grazing the ground, which the exact flow reads as a heel strike or not by the
    sign of a ~1e-7 m distance."""
    model = request.build_model()
    gait = judge(request, model, problem, solution)
    return dict(status=gait.status, reason=gait.reason, transcription_error=gait.transcription_error,
                resim_error=gait.resim_error, resim_step_m=gait.resim_step_length,
                max_floquet=float(np.max(np.abs(gait.floquet))) if gait.floquet.size else None,
                lowest_swing_foot=lowest_swing_foot(model, problem, solution))


def solve_step(request, w, duals, options, refine_below: float = REFINE_BELOW, deep: int = 0) -> tuple[dict, Any]:
    """One warm solve of the chain at ``request``: its row and the solution (a converged step
    the judge fails with a transcription error below ``refine_below`` is searched again,
    ``bench.gaits_deep_refine.refined_row`` with ``deep`` deeper refinements)."""
    problem, solver = cached_solver(request, request.intervals, options)
    start = time.perf_counter()
    solution = solver.solve(w, nlp_parameters(request), CAP_S, duals)
    row = dict(speed_kmh=request.speed_kmh, ipopt_status=solution.status, success=bool(solution.success),
               iterations=solution.iterations, wall_s=time.perf_counter() - start, cost=float(solution.cost),
               constraint_violation=float(solution.constraint_violation), **_binding(request, solution, {}))
    if solution.success:
        row["energy"] = energy(request, problem, solution)
        row["judge"] = verdict(request, problem, solution)
        if row["judge"]["status"] != "solved" and (row["judge"]["transcription_error"] or math.inf) < refine_below:
            row["refined"] = refined_row(request, solution, deep)
    return row, solution


class SeedUnusable(ValueError):
    """The table's row at a chain's seed holds no stored optimum of the chain's plain step
    NLP (failed, another knee sequence, or a touch retry's optimum of another layout)."""


def seed_optimum(sequence: str, point: tuple[float, float, float], table_path: Path = TABLE) -> tuple[int, np.ndarray]:
    """(intervals, optimum) of the table's stored ``sequence`` optimum at ``point`` (km/h,
    m, deg): a refined row's payload is on its own mesh (e.g. 81 intervals). Raises
    ``SeedUnusable`` (one line) when the row has none: a touched row's payload is of the
    touch NLP's layout (it crashed as a TypeError at -4.3 deg 0.9 m)."""
    table = read_table(table_path)
    k = next((k for k in range(len(table["status"]))
              if (table["speed_kmh"][k], table["step_length_m"][k], table["slope_deg"][k]) == point), None)
    if k is None:
        raise SeedUnusable(f"the table has no point {point}")
    found = stored_iterate(table_path.with_suffix(".warm"), table, k, table_config(table, "kneed", k))
    if found is None:
        raise SeedUnusable(f"the table's point {point} ({table['status'][k]}, {table['candidates'][k]}) stores no "
                           f"optimum of the plain {sequence} NLP")
    request, w = found
    if request.knee_sequence != sequence:
        raise SeedUnusable(f"the table's point {point} is {request.knee_sequence}, not {sequence}")
    return request.nodes, w


def part_key(text: str) -> str:
    """``--part``'s argument as a ``CHAINS`` key ('1.0' -> '1', '-4.3_0.50' -> '-4.3_0.5');
    raises argparse's ValueError for another text."""
    key = "_".join(f"{float(t):g}" for t in text.split("_"))
    if key not in CHAINS:
        raise ValueError(text)
    return key


def run_chain(key: str, deadline: float, save: Callable[[dict], None], refine_below: float = REFINE_BELOW,
              deep: int = 0) -> dict[str, Any]:
    """The chain ``CHAINS[key]`` (``save(part)`` after every step); stops starting steps
    after ``deadline`` (perf_counter) and marks the part unfinished. With another
    ``refine_below`` than ``REFINE_BELOW`` (e.g. inf: every converged step the judge fails,
    a scuff too) the part is stored as 'KEY refine<VALUE', with ``deep`` deeper refinements
    (``bench.gaits_deep_refine``) as '... deepN'."""
    name = (key if refine_below == REFINE_BELOW else f"{key} refine<{refine_below:g}") + (f" deep{deep}" if deep else "")
    slope, step_m, seed_kmh, sequence, last = CHAINS[key]
    sign = 1.0 if last > seed_kmh else -1.0          # the ladder climbs sign x speed
    seed = (seed_kmh, step_m, slope)
    try:
        (nodes, w), duals = seed_optimum(sequence, seed), _seed_duals(sequence, seed)
    except SeedUnusable as exc:               # recorded, and the run goes on to the next chain
        part = dict(key=name, slope_deg=slope, step_length_m=step_m, seed_kmh=seed_kmh, knee_sequence=sequence,
                    intervals=None, steps=[], finished=True, seed_error=str(exc), loadavg=list(os.getloadavg()))
        save(part)
        return part

    def at(point):
        """The chain's request at ``point`` (km/h, m, deg), on the seed's mesh."""
        return dataclasses.replace(_request(sequence, point), nodes=nodes)

    options = SolverOptions(max_iter=MAX_ITER, extra=dict(WARM_OPTIONS))
    part = dict(key=name, slope_deg=slope, step_length_m=step_m, seed_kmh=seed_kmh, knee_sequence=sequence,
                intervals=nodes, last_kmh=last, refine_below=refine_below, deep=deep, steps=[],
                finished=False, loadavg=list(os.getloadavg()))
    solved, failed, left = seed_kmh, None, 1
    row, _ = solve_step(at(seed), w, duals, options, refine_below, deep)   # the seed itself
    part["steps"].append(dict(row, seed=True))
    save(part)
    while (u := ladder_next(sign * solved, None if failed is None else sign * failed, STEP_KMH, sign * last,
                            left)) is not None:
        speed = sign * u
        if time.perf_counter() > deadline:
            return part
        if failed is not None:
            left -= 1
        row, solution = solve_step(at((speed, step_m, slope)), w, duals, options, refine_below, deep)
        part["steps"].append(row)
        part["loadavg"] = list(os.getloadavg())
        print(f"{slope:+g} deg {step_m:g} m {speed:g} km/h: {row['ipopt_status']}, {row['iterations']} it, "
              f"judge {row.get('judge', {}).get('status', '-')}", file=sys.stderr, flush=True)
        if solution.success:
            solved, w, duals = speed, solution.w, (solution.lam_g, solution.lam_x)
        else:
            failed = speed
        save(part)
    part["finished"] = True
    save(part)
    return part


def _fmt(value, spec: str) -> str:
    """``value`` formatted with ``spec``, or '-' when there is none."""
    return "-" if value is None else format(value, spec)


def pressed(row: dict) -> str:
    """The two constraint kinds with the largest inequality multipliers (active rows) of a
    converged step, or the two largest violations of one that did not converge."""
    if row["success"]:
        kinds = sorted(((k, v) for k, v in row["constraints"].items() if v["max_multiplier"]),
                       key=lambda kv: -kv[1]["max_multiplier"])[:2]
        return ", ".join(f"{k} {v['max_multiplier']:.3g} ({v['active']})" for k, v in kinds)
    kinds = sorted(row["constraints"].items(), key=lambda kv: -kv[1]["max_violation"])[:2]
    return "violated: " + ", ".join(f"{k} {v['max_violation']:.2g}" for k, v in kinds)


def outcome(row: dict) -> str:
    """The judge's verdict (and the refinement's) of a step, in a few words."""
    j = row.get("judge")
    if j is None:
        return "not converged"
    low = j["lowest_swing_foot"]
    text = (f"{j['status']}, transcription {_fmt(j['transcription_error'], '.2g')}, re-simulated step "
            f"{_fmt(j['resim_step_m'], '.3g')} m, max mult. {_fmt(j['max_floquet'], '.3g')}; lowest swing foot "
            f"{low['height_m']:.1e} m, {low['ahead_m']:.1e} m ahead, at {low['node_fraction']:.2f} of the step")
    if row.get("refined"):
        f = row["refined"]
        deeper = f" ({f['deeper']} deeper)" if f.get("deeper") else ""
        text += (f"; refined on {f['intervals']} intervals{deeper}: {f['status']}, transcription "
                 f"{_fmt(f['transcription_error'], '.2g')}, cost {f['cost']:.4g}, max mult. {_fmt(f['max_floquet'], '.3g')}")
    return text


def exact(row: dict) -> bool:
    """Whether a step is an exact gait (judged solved, or solved by the refinement)."""
    return (row.get("judge") or {}).get("status") == "solved" or (row.get("refined") or {}).get("status") == "solved"


def order(part: dict) -> tuple[float, float]:
    """Report order: slope from uphill down, then step length."""
    return -part.get("slope_deg", 4.3), part["step_length_m"]


def summary(part: dict) -> dict[str, Any]:
    """Farthest converged speed from the seed (the highest when the chain climbs in speed, the lowest when it descends), the
    farthest speed with an exact gait, first non-converged speed, and the controls on a
    bound (multipliers) at the farthest converged step."""
    steps = [r for r in part["steps"] if not r.get("seed")]
    converged = [r for r in part["steps"] if r["success"]]
    up = part["last_kmh"] > part["seed_kmh"] if "last_kmh" in part else part.get("slope_deg", 4.3) > 0
    far = (lambda r: r["speed_kmh"]) if up else (lambda r: -r["speed_kmh"])
    top = max(converged, key=far) if converged else None
    return dict(highest_converged_kmh=top and top["speed_kmh"],
                highest_exact_kmh=max((r for r in part["steps"] if exact(r)), key=far, default={}).get("speed_kmh"),
                exact_kmh=[r["speed_kmh"] for r in steps if exact(r)],
                first_not_converged_kmh=next((r["speed_kmh"] for r in steps if not r["success"]), None),
                bounds_at_highest=top and top["controls_at_bounds"])


def markdown(report: dict) -> str:
    """The report: a summary line per chain, then each chain's steps."""
    lines = ["# Kneed Walker along the speed on a fixed slope: where a gait family ends, what binds",
             "", "`python -m bench.gaits_reach` (see its docstring): per slope and step length, warm continuation "
             f"from the committed table's fastest solved +4.3 deg gait (strike-release) in steps of {STEP_KMH:g} km/h to "
             "7 km/h, or from its slowest solved downhill gait (its knee sequence) down to 3 km/h, or (+4.3 deg keys "
             "SLOPE_STEP) down from a +4.3 deg gait the table's ladder stage solved (one halving after a "
             "step that does not converge, then the chain ends); Radau-5 on the seed's mesh (54 "
             f"intervals unless the seed row was refined), at most {MAX_ITER} IPOPT iterations and {CAP_S:g} s per step. Energies in J/kg per step of the "
             "transcribed step (positive: put in). Multipliers: |bound multiplier| (cost per unit of the control).", "",
             *[f"- `{c['command']}` (code {c['code']}, load {c['loadavg'][0]:.1f})" for c in report.get("commands", [])],
             "",
             "| deg | m | knee sequence | seed km/h | farthest converged km/h | exact gaits at km/h | first not "
             "converged km/h | controls on a bound at the farthest converged (multiplier) | finished | refined "
             "below |", "|---|---|---|---|---|---|---|---|---|---|"]
    for key, part in sorted(report["parts"].items(), key=lambda kv: order(kv[1])):
        s = summary(part)
        bounds = ", ".join(f"{n}={b['value']:.3g} {b['bound']} ({b['multiplier']:.2g})"
                           for n, b in (s["bounds_at_highest"] or {}).items())
        lines.append(f"| {part.get('slope_deg', 4.3):+g} | {part['step_length_m']:g} | "
                     f"{part.get('knee_sequence', 'strike-release')} | {part['seed_kmh']:g} | "
                     f"{_fmt(s['highest_converged_kmh'], 'g')} | "
                     f"{', '.join(f'{v:g}' for v in s['exact_kmh']) or 'none'} | "
                     f"{_fmt(s['first_not_converged_kmh'], 'g')} | {bounds} | {'yes' if part['finished'] else 'no'} | "
                     f"{part.get('refine_below', REFINE_BELOW):g} |")
    for key, part in sorted(report["parts"].items(), key=lambda kv: order(kv[1])):
        lines += ["", f"## {part.get('slope_deg', 4.3):+g} deg, {part['step_length_m']:g} m, refined below "
                  f"{part.get('refine_below', REFINE_BELOW):g} "
                  f"(load average at the end {part['loadavg'][0]:.1f})", "",
                  *([f"Not run: {part['seed_error']}.", ""] if part.get("seed_error") else []),
                  "| km/h | IPOPT, its, s | cost | largest multipliers (active rows) | controls on a bound (multiplier) | "
                  + " | ".join(ENERGY_TERMS) + " | judge |", "|---" * (6 + len(ENERGY_TERMS)) + "|"]
        for r in part["steps"]:
            bounds = ", ".join(f"{n}={b['value']:.3g} {b['bound']} ({b['multiplier']:.2g})"
                               for n, b in r["controls_at_bounds"].items())
            e = r.get("energy") or {}
            lines.append(f"| {r['speed_kmh']:g}{' (seed)' if r.get('seed') else ''} | {r['ipopt_status']}, "
                         f"{r['iterations']}, {r['wall_s']:.0f} | {r['cost']:.4g} | {pressed(r)} | {bounds} | "
                         + " | ".join(_fmt(e.get(t), '.3f') for t in ENERGY_TERMS) + f" | {outcome(r)} |")
    return "\n".join(lines) + "\n"


def write(path: Path, report: dict) -> None:
    """The JSON (the numbers first) and the markdown beside it, atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    with atomic_path(path.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(report), encoding="utf-8")


def code_version() -> str:
    """The package's git commit (with ``+changes`` when the work tree differs), or 'unknown'."""
    root = Path(__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "diff", "--quiet", "HEAD", "--", "bench", "ocp", "problems", "dynamics"],
                               cwd=root).returncode != 0
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


def main(argv: Sequence[str] | None = None) -> int:
    """The command line: run the chains (``--part``) into ``--out``, the command recorded."""
    p = argparse.ArgumentParser(prog="python -m bench.gaits_reach", description=__doc__.split("\n\n")[0])
    p.add_argument("--part", action="append", type=part_key, metavar="KEY",
                   help="chain(s) to run: an uphill step length in m (+4.3 deg) or SLOPE_STEP downhill, e.g. "
                        f"--part=-4.3_0.5 (with '=': it starts with '-'); default: all ({', '.join(CHAINS)})")
    p.add_argument("--max-seconds", type=float, default=math.inf, help="no step starts after this many s")
    p.add_argument("--refine-below", type=float, default=REFINE_BELOW,
                   help=f"search again a converged step the judge fails with a transcription error below this "
                        f"(default {REFINE_BELOW:g}; inf: every one, scuffs too; the part is stored as 'KEY refine<VALUE')")
    p.add_argument("--deep", type=int, default=0, help="deeper refinements (x1.5 intervals each) of a searched-again "
                   "step still failing with a converged NLP (bench.gaits_deep_refine; default 0)")
    p.add_argument("--out", type=Path, default=Path("results/bench/gaits_reach.json"), help="JSON output path")
    args = p.parse_args(argv)
    if not args.max_seconds > 0:
        p.error("--max-seconds must be positive")
    if args.deep < 0:
        p.error("--deep must be >= 0")
    report = json.loads(args.out.read_text(encoding="utf-8")) if args.out.exists() else {"parts": {}}
    report.setdefault("commands", []).append(dict(command=" ".join(["python -m bench.gaits_reach", *(
        sys.argv[1:] if argv is None else argv)]), code=code_version(), loadavg=list(os.getloadavg())))
    deadline = time.perf_counter() + args.max_seconds

    def save(part: dict) -> None:
        report["parts"][part["key"]] = part
        write(args.out, report)

    for key in args.part or list(CHAINS):
        if run_chain(key, deadline, save, args.refine_below, args.deep)["finished"] is False:
            break
    return 0


if __name__ == "__main__":
    sys.exit(main())
