"""Benchmark: one Kneed Walker gait (slope 4.3 deg, 5 km/h, 0.7 m) solved two ways, and
gait-table throughput with 1 and 2 workers.

(a) this package: ``problems.gaits.candidates.find_gait`` (direct transcription,
    Hermite-Simpson, IPOPT with exact Hessians); if the cold solve on the slope is not
    judged solved, also the continuation path (level ground, then warm start on the slope).
(b) the thesis's approach as a baseline: single shooting with fixed-step RK4 (dt = 1/300 s)
    through the hybrid dynamics (``ocp.simulate_rk4.simulate_rk4``: knee stops and locks, heel
    strike; ``bench.gaits_shooting``), forward-difference gradients, scipy SLSQP over the post-strike state x0 (10)
    and the 10 controls; equality constraints periodicity x_plus - x0 = 0, step length
    0.7 m and speed 5/3.6 m/s; cost (4.9) 0.62 iota^1.5 + sum_j a_j / T int tau_j^2 dt.
    Run once from the package's cold-start guess and once from the package's answer.

Both answers are re-simulated with the adaptive integrator (``ocp.stride.stride``) and
their costs re-evaluated with the same RK4 cost at a fine step (dt = 1/3000 s).
Times are wall-clock seconds; costs per unit body mass as in the thesis.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi
import numpy as np
import scipy

from bench.gaits_shooting import DT, FD_STEP, FINE_DT, REQUEST, T_END, Shooting, evaluate
from bench.gaits_command import command_markdown, time_command
from bench.gaits_fast import fast_markdown, run_fast
from bench.gaits_split import run_split, split_markdown
from ocp.grid import Grid
from ocp.sweep import run_sweep
from ocp.sweep_store import SweepStore
from problems.common.atomic import atomic_path
from problems.gaits.candidates import candidate_requests, find_candidates, find_gait
from problems.gaits.judge import best_gait
from problems.gaits.step import initial_guess, step_problem
from problems.gaits.table import axis_values
from problems.gaits.table_points import TableConfig, solve_point, table_fields
from problems.gaits.walkers import ANTHROPOMORPHIC, AUTO

def gait_record(gait, whole_s: float, path: str) -> dict:
    sol = gait.solution
    return dict(path=path, whole_s=whole_s, ipopt_s=sol.wall_time, iterations=sol.iterations, status=gait.status,
                reason=gait.reason, ipopt_status=sol.status, cost=sol.cost, constraint_violation=sol.constraint_violation,
                resim_error=gait.resim_error, transcription_error=getattr(gait, "transcription_error", None),
                period_s=gait.period, speed_kmh=3.6 * gait.speed, step_length_m=gait.step_length,
                controls={k: float(v) for k, v in gait.controls.items()}, x0=np.asarray(gait.x0).tolist())


def run_package() -> tuple[list[dict], object]:
    """``find_gait`` as the CLI runs it (knee sequence auto): each candidate sequence timed
    on its own, one after the other (cold: coarse level solve, slope continuation, one
    refinement), then all candidates searched at once in one process per core, as
    ``python -m problems.cyclic_gaits`` does by default."""
    records, gaits = [], []
    for candidate in candidate_requests(REQUEST):
        start = time.perf_counter()
        gaits.append(find_gait(candidate))
        records.append(gait_record(gaits[-1], time.perf_counter() - start,
                                   f"cold find_gait on 4.3 deg, knee sequence {candidate.knee_sequence}"))
        print(f"package {candidate.knee_sequence}: {gaits[-1].status} in {records[-1]['whole_s']:.1f} s", file=sys.stderr)
    workers = os.cpu_count() or 1
    start = time.perf_counter()
    gait = best_gait(find_candidates(candidate_requests(REQUEST), workers=workers))
    records.append(gait_record(gait, time.perf_counter() - start,
                               f"auto (all candidates, {workers} processes; best: {gait.request.knee_sequence})"))
    print(f"package auto with {workers} processes: {gait.status} in {records[-1]['whole_s']:.1f} s", file=sys.stderr)
    return records, gait


def throughput(config: TableConfig, grid: Grid, seed: dict, workers: int) -> dict:
    """Points/s of the gait-table machinery on ``grid`` into a temporary store."""
    with tempfile.TemporaryDirectory() as tmp:
        store = SweepStore(Path(tmp) / "table.csv", grid, table_fields(config.walker))
        summary = run_sweep(grid, functools.partial(solve_point, config), store, workers=workers,
                            seed_index=grid.index(seed), progress=False)
        statuses = [row["status"] for row in store.rows().values()]
    return dict(workers=workers, points=grid.size, solved=summary.solved, failed=summary.failed,
                wall_s=summary.wall_seconds, points_per_second=summary.points_per_second,
                statuses_solved=statuses.count("solved"))


def machine() -> dict:
    def git(*args):
        return subprocess.run(["git", *args], capture_output=True, text=True).stdout.strip()
    return dict(nproc=os.cpu_count(), platform=platform.platform(), cpu=platform.processor() or platform.machine(),
                python=sys.version.split()[0], casadi=casadi.__version__, numpy=np.__version__, scipy=scipy.__version__,
                git_commit=git("rev-parse", "HEAD"), git_dirty=git("status", "--short", "--untracked-files=no").splitlines(),
                loadavg_start=os.getloadavg())


def write_atomic(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m bench.gaits", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true",
                   help="smoke run: 60 s baseline budget, AW throughput on 3 x 3 points only")
    p.add_argument("--budget", type=float, help="wall-time budget per baseline run, s (default 600; --quick 60)")
    p.add_argument("--max-iter", type=int, default=500, help="SLSQP maxiter (default 500)")
    p.add_argument("--package-only", action="store_true",
                   help="rerun only the package's searches and the comparison, keeping the baseline runs and the "
                        "throughput stored in OUT/gaits.json (the baseline does not depend on the package's search)")
    p.add_argument("--reevaluate", action="store_true",
                   help="only recompute the evaluations and the comparison of the answers stored in OUT/gaits.json")
    p.add_argument("--split", action="store_true",
                   help="only the per-point split (build, solve, re-simulate, Floquet) before and after issue 16 "
                        "(bench.gaits_split), stored beside the other results in OUT/gaits.json")
    p.add_argument("--main-command", action="store_true",
                   help="only the whole-command wall time of python -m problems.cyclic_gaits --slope 4.3 (median of "
                        "3 fresh processes, bench.gaits_command), stored beside the other results in OUT/gaits.json")
    p.add_argument("--fast", action="store_true",
                   help="only the fast path (re-solve from a stored optimum and its multipliers on quickly built "
                        "derivatives) and the wall-time cap, before and after (bench.gaits_fast), stored beside the "
                        "other results in OUT/gaits.json")
    p.add_argument("--failures", action="store_true",
                   help="only print the failed points' cost before and after, the projected full KW table time and "
                        "the projection with bent-contact not tried on the points that fail (bench.gaits_failures_report."
                        "skip_lines), "
                        "computed from the traces in OUT/gaits_failures_before.json and OUT/gaits_failures_after.json "
                        "(python -m bench.gaits_failures measures them)")
    p.add_argument("--before-tree", type=Path,
                   help="with --main-command: also time the command in this source tree (e.g. an export of an "
                        "earlier commit), right after, under the same load")
    p.add_argument("--runs", type=int, default=3, help="with --main-command: runs of the command (default 3)")
    p.add_argument("--before-runs", type=int, default=3,
                   help="with --main-command --before-tree: runs of the command in that tree (default 3)")
    p.add_argument("--out", type=Path, default=Path("results/bench"), help="output directory (default results/bench)")
    return p


def package_answer(report: dict) -> dict:
    """The package record whose answer is compared: the auto search (the best candidate)."""
    return report["package"][-1]


def finish(report: dict) -> None:
    """Evaluate every final answer with the same yardsticks; the comparison."""
    model = REQUEST.build_model()
    best = package_answer(report)
    best["evaluated"] = evaluate(model, best["x0"], [best["controls"][c] for c in model.control_names])
    for run in report["baseline"].values():
        run["evaluated"] = evaluate(model, run["x0"], [run["controls"][c] for c in model.control_names])
    all_time = best["whole_s"]   # auto: every candidate sequence, as the CLI runs it
    winner = next((r for r in report["package"][:-1] if r["status"] == "solved"
                   and r["cost"] == best["cost"]), best)
    cold, warm = report["baseline"]["from_cold_guess"], report["baseline"]["from_package_answer"]
    report["comparison"] = dict(
        package_solved=best["status"] == "solved", package_answer_from=best["path"],
        package_time_s=winner["whole_s"], package_time_all_attempts_s=all_time, package_ipopt_s=winner["ipopt_s"],
        baseline_time_s=cold["wall_s"], baseline_converged=cold["converged"],
        speed_ratio=cold["wall_s"] / winner["whole_s"], speed_ratio_all_attempts=cold["wall_s"] / all_time,
        speed_ratio_ipopt_only=cold["wall_s"] / winner["ipopt_s"],
        package_fine_cost=best["evaluated"]["cost_fine"], baseline_fine_cost=cold["evaluated"]["cost_fine"],
        baseline_from_package_fine_cost=warm["evaluated"]["cost_fine"],
        package_resim_error=best["evaluated"]["resim_error"], baseline_resim_error=cold["evaluated"]["resim_error"],
        baseline_from_package_resim_error=warm["evaluated"]["resim_error"])


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    budget = args.budget if args.budget is not None else (60.0 if args.quick else 600.0)
    command = " ".join(["python -m bench.gaits", *(sys.argv[1:] if argv is None else argv)])

    def save() -> None:                # rewritten after each section: an interrupted run keeps its results
        write_atomic(args.out / "gaits.json", json.dumps(report, indent=2, default=float) + "\n")

    if args.failures:
        from bench.gaits_failures_report import compare_lines, projection_lines, skip_lines
        before, after = (json.loads((args.out / f"gaits_failures_{k}.json").read_text()) for k in ("before", "after"))
        print("\n".join(compare_lines(before, after) + ["", "Before:"] + projection_lines(before)
                        + ["", "After:"] + projection_lines(after, before)
                        + ["", "Levers (issue 16 item 3): bent-contact's cold fallback, or bent-contact, not tried "
                               "where it fails:"]
                        + skip_lines(after, before)))
        return 0
    if args.package_only:
        report = json.loads((args.out / "gaits.json").read_text())
        report["command"] = f"{report['command']} && {command}"
        report["machine_package"] = machine()
        report["package"], _ = run_package()
        finish(report)
        save()
        write_atomic(args.out / "gaits.md", markdown(report))
        return 0
    if args.split:
        report = json.loads((args.out / "gaits.json").read_text())
        report["command"] = f"{report['command']} && {command}"
        report["point_split"] = run_split()
        report["point_split"]["machine"] = machine()
        save()
        write_atomic(args.out / "gaits.md", markdown(report))
        return 0
    if args.fast:
        report = json.loads((args.out / "gaits.json").read_text())
        report["command"] = f"{report['command']} && {command}"
        report["fast_path"] = run_fast()
        report["fast_path"]["machine"] = machine()
        save()
        write_atomic(args.out / "gaits.md", markdown(report))
        return 0
    if args.main_command:
        report = json.loads((args.out / "gaits.json").read_text())
        report["command"] = f"{report['command']} && {command}"
        report["main_command"] = {"after": time_command(Path.cwd(), runs=args.runs)}
        save()                          # kept if the before tree's runs are cut short
        if args.before_tree is not None:
            report["main_command"]["before"] = time_command(args.before_tree, runs=args.before_runs)
            save()
        write_atomic(args.out / "gaits.md", markdown(report))
        return 0
    if args.reevaluate:
        report = json.loads((args.out / "gaits.json").read_text())
        report["command"] = f"{report['command']} && {command}"
        finish(report)
        save()
        write_atomic(args.out / "gaits.md", markdown(report))
        return 0
    report = dict(command=command, machine=machine(), request=dataclasses.asdict(REQUEST),
                  baseline_settings=dict(dt_s=DT, fine_dt_s=FINE_DT, t_end_s=T_END, budget_s=budget,
                                         max_iter=args.max_iter, fd_step=FD_STEP, ftol=1e-10))
    model = REQUEST.build_model()
    names = model.control_names

    report["package"], package_gait = run_package()
    best = package_answer(report)
    # the baseline starts from the package's own cold-start guess (of the winning sequence)
    guess_request = package_gait.request
    problem = step_problem(guess_request, model, guess_request.intervals)
    guess = initial_guess(guess_request, model, problem)
    starts = {"from_cold_guess": np.r_[np.asarray(guess["X0"])[0], np.asarray(guess["P"]).ravel()],
              "from_package_answer": np.r_[best["x0"], [best["controls"][c] for c in names]]}
    report["baseline"] = {}
    save()
    for label, z0 in starts.items():
        run = report["baseline"][label] = Shooting(model, DT, budget).solve(z0, args.max_iter)
        print(f"baseline {label}: {run['message']} in {run['wall_s']:.1f} s, cost {run['cost']:.4g}, "
              f"violation {run['constraint_violation']:.2g}", file=sys.stderr)
        save()
    finish(report)

    quick_aw = Grid.of(speed_kmh=(4.0, 5.0, 6.0), step_length_m=(0.6, 0.7, 0.8), slope_deg=(0.0,))
    full_aw = Grid.of(speed_kmh=axis_values(ANTHROPOMORPHIC.table_axes["speed_kmh"]),
                      step_length_m=axis_values(ANTHROPOMORPHIC.table_axes["step_length_m"]), slope_deg=(0.0,))
    level = dict(speed_kmh=5.0, step_length_m=0.7, slope_deg=0.0)
    tables = [("anthropomorphic", quick_aw if args.quick else full_aw)]
    if not args.quick:
        tables.insert(0, ("kneed", Grid.of(speed_kmh=(4.5, 5.0, 5.5), step_length_m=(0.7,), slope_deg=(0.0,))))
    report["throughput"] = {}
    for model_name, grid in tables:
        config = TableConfig(model_name, "hermite-simpson", 0, AUTO)
        runs = [throughput(config, grid, level, w) for w in (1, 2)]
        report["throughput"][model_name] = dict(grid={n: list(v) for n, v in grid.axes}, runs=runs,
                                                ratio_2_over_1=runs[1]["points_per_second"] / runs[0]["points_per_second"])
        print(f"throughput {model_name}: " + ", ".join(f"{r['workers']}w {r['points_per_second']:.3f} pt/s" for r in runs),
              file=sys.stderr)
        save()
    report["machine"]["loadavg_end"] = os.getloadavg()
    save()
    write_atomic(args.out / "gaits.md", markdown(report))
    return 0


def _f(v, fmt=".4g"):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def _package_rerun(r: dict) -> list[str]:
    """A line saying where the package rows were measured, when ``--package-only`` redid them."""
    m = r.get("machine_package")
    if m is None:
        return []
    return ["", f"The package rows were measured again later (`--package-only`) at commit {m['git_commit'][:10]} "
                f"(load average {m['loadavg_start'][0]:.1f} at start); the baseline and throughput rows are those above."]


def markdown(r: dict) -> str:
    m, c = r["machine"], r["comparison"]
    dirty = f", uncommitted: {' '.join(s.split()[-1] for s in m['git_dirty'])}" if m["git_dirty"] else ""
    lines = ["# Kneed Walker gait benchmark (slope 4.3 deg, 5 km/h, 0.7 m)", "",
             f"Made by `{r['command']}` on {m['nproc']} cores (load average {m['loadavg_start'][0]:.1f} at start, "
             f"{m.get('loadavg_end', [math.nan])[0]:.1f} at end), Python {m['python']}, CasADi {m['casadi']}, "
             f"commit {m['git_commit'][:10]}{dirty}.", *_package_rerun(r), "",
             "Resim error: max|x_plus - x0| of one adaptive step from the answer (DOP853 default steps / max_step 0.01 s). "
             "Common cost: the thesis cost by RK4 at 1/3000 s.", "",
             f"Baseline: RK4 dt = {r['baseline_settings']['dt_s']:.5g} s, forward differences, SLSQP, "
             f"{r['baseline_settings']['budget_s']:.0f} s budget per run.", "",
             "| run | wall s | iterations | cost (own) | common cost | constraint viol. (own) | resim error | "
             "resim km/h, m | verdict |",
             "|---|---|---|---|---|---|---|---|---|"]

    def resim(ev):
        if not ev:
            return "- | -"
        a, b = ev["adaptive"], ev["adaptive_max_step"]
        speed = f"{_f(a.get('speed_kmh'), '.4f')}, {_f(a.get('step_length_m'), '.4f')}"
        return f"{_f(a['resim_error'], '.2g')} / {_f(b['resim_error'], '.2g')} | {speed}"

    for p in r["package"]:
        ev = p.get("evaluated")
        lines.append(f"| package: {p['path']} | {p['whole_s']:.1f} (final IPOPT {p['ipopt_s']:.1f}) | {p['iterations']} | "
                     f"{_f(p['cost'])} | {_f(ev and ev['cost_fine'])} | {_f(p['constraint_violation'], '.2g')} | "
                     f"{resim(ev)} | {p['status']}: {p['ipopt_status']} |")
    for label, b in r["baseline"].items():
        ev = b["evaluated"]
        lines.append(f"| baseline {label.replace('_', ' ')} | {b['wall_s']:.1f} | {b['iterations']} ({b['simulations']} sims) | "
                     f"{_f(b['cost'])} | {_f(ev['cost_fine'])} | {_f(b['constraint_violation'], '.2g')} | {resim(ev)} | "
                     f"{'converged' if b['converged'] else 'not converged'}: {b['message']} |")
    answers = [(f"package ({p['path']})", p.get("evaluated")) for p in r["package"]]
    answers += [(f"baseline {k.replace('_', ' ')}", b["evaluated"]) for k, b in r["baseline"].items()]
    for label, ev in answers:
        if ev and ev["adaptive"].get("events") != ev["adaptive_max_step"].get("events"):
            lines.append(f"\nNote: for {label} the default-step adaptive re-simulation sees events "
                         f"{ev['adaptive'].get('events')}, but with max_step 0.01 s (and RK4) "
                         f"{ev['adaptive_max_step'].get('events')}: a brief grazing knee-limit contact is stepped over.")
    lines += ["", f"Package answer compared: {c['package_answer_from']} ({'solved' if c['package_solved'] else 'NOT a gait'}). "
                  f"Speed ratio baseline (from the cold guess) / package: {c['speed_ratio']:.3g} (that find_gait path), "
                  f"{c['speed_ratio_all_attempts']:.3g} (all package attempts), {c['speed_ratio_ipopt_only']:.3g} "
                  f"(final IPOPT solve only).", "",
              "| table | grid points | workers | wall s | points/s |", "|---|---|---|---|---|"]
    for name, t in r.get("throughput", {}).items():
        for run in t["runs"]:
            lines.append(f"| {name} | {run['points']} ({run['solved']} solved) | {run['workers']} | "
                         f"{run['wall_s']:.1f} | {run['points_per_second']:.3f} |")
    if "point_split" in r and all("judge_s" in row for row in r["point_split"]["rows"]):
        lines += split_markdown(r["point_split"])
    if "main_command" in r:
        lines += command_markdown(r["main_command"])
    if "fast_path" in r:
        lines += fast_markdown(r["fast_path"])
    lines += ["", "All numbers and the settings: `gaits.json` beside this file.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
