"""The markdown of ``bench.gaits_nlp_split``: the NLP-level split of each case as committed
(a typical solved table solve against a typical failed attempt) and the IPOPT-option
variants side by side (CPU-second ratios, same optima)."""

from __future__ import annotations

import csv
import math
import re
import statistics
from pathlib import Path

import numpy as np

HEAD = ("# Kneed Walker table solves at the NLP level: solved against failed, and IPOPT levers (issue 16 item 3)\n\n"
        "`python -m bench.gaits_nlp_split` (see its docstring); `--report` writes this file from "
        "`gaits_nlp_split.json`. Every case is one warm solve as the committed table makes it, from the optimum and "
        "multipliers stored at a solved point (strike-release, Radau-5, 54 intervals, 4654 unknowns): `first-pass` a "
        "first-pass solve one speed step from a solved neighbour (at most 300 iterations), `rung` the first rung of "
        "a ladder the committed table lists as failed (at most 120 iterations and 90 CPU s). CPU seconds are IPOPT's "
        "own timing statistics (robust to the load of the shared 2-core machine); wall seconds stretch with the load "
        "(given per case).\n\n"
        "Runs (general slot, shared machine, load 5-12, the gait code as at 233786e): job 1 (17:48-17:54 UTC) "
        "`python -m bench.gaits_nlp_split --variants committed,amf`, job 2 (17:55-18:14) `--variants "
        "committed,metis,pivtolmax`, job 4 (18:26-) `--variants committed,blas1`; each job's committed rows replaced "
        "the earlier job's (the same iterations and costs to the 10 digits the logs print; the CPU seconds of the "
        "same solves differ with the load), so the variants of jobs 1-2 are compared with job 4's committed rows.\n\n"
        "Findings (numbers in the tables below): (1) most of a solve's IPOPT CPU time is MUMPS (the numeric "
        "factorisations most of it), about a fifth the derivative evaluations, and the cost per iteration is about "
        "the same whether the solve converges or not: a failed rung costs its 120 iterations, a few times a typical "
        "solved solve; compiled derivative code could save at most the evaluations' share (CasADi's JIT evaluated "
        "no faster than the expanded graph, `ocp/solve.py`). (2) No IPOPT option tried is a lever that keeps the "
        "optima: MUMPS's AMF or METIS ordering change the pivots, so the iterates; AMF is faster on most cases of "
        "one job (same-job geometric mean in the last table) but lands on another optimum at s5 and is several "
        "times slower at f3, METIS is slower; a pivot tolerance capped at 1e-4 leaves every iterate unchanged "
        "(IPOPT never raised it that far here), and so does one OpenBLAS "
        "thread instead of the default one per core (the timers count every thread: none was spinning). "
        "(3) The one-time build and the judge (most of it the Floquet multipliers) are small beside the IPOPT "
        "iterations of the failed attempts (last section).\n")


def _solves(row: dict) -> list[dict]:
    return row["solves"]


def _sum(row: dict, key: str) -> float:
    return sum(s[key] for s in _solves(row))


def _its(row: dict) -> int:
    return sum(s["iterations"] for s in _solves(row))


def _factorisation(row: dict) -> float:
    """Numeric factorisations' CPU s: the linear solver's time less symbolic and back-solves."""
    return sum(s["linear_solver_cpu_s"] - s["symbolic_cpu_s"] - s["back_solve_cpu_s"] for s in _solves(row))


def _target(row: dict) -> str:
    return ", ".join(f"{v:.4g}" for v in row["target"])


def split_lines(rows: list[dict]) -> list[str]:
    """One line per case as committed: where the CPU time of its IPOPT solves goes."""
    lines = ["## The split as committed", "",
             "IPOPT CPU s = the whole algorithm (restoration phase included); of it linear solver = MUMPS (numeric "
             "factorisations: its time less the symbolic factorisation and the back-solves), functions = all "
             "derivative evaluations (of them the Hessian), the rest IPOPT's own vector work. Corrected = "
             "iterations whose KKT matrix needed an inertia correction (each is factorised again); "
             "restoration = iterations in IPOPT's restoration phase. Judge: one stride from the transcription's x0 "
             "(re-simulate), the fixed-point polish (refine), the Floquet multipliers from the integrator's "
             "sensitivities; wall s: the judge timed whole, its parts measured again apart right after it on the same "
             "states (`bench.gaits_split.judge_parts`), so under the load they can add up to more than the whole "
             "(refine = the whole less the other two, at least 0). Build: the one-time expanded derivatives of the "
             "NLP structure (once per process and knee sequence; 0 when an earlier case of the process built "
             "them), wall s.", "",
             "| case | km/h, m, deg | status | solves (intervals) | iterations | IPOPT CPU s | ms per iteration "
             "| linear solver % (factorise, back-solve) | functions % (Hessian) | corrected | restoration "
             "| line-search trials "
             "| judge s (re-simulate, refine, Floquet) | build s | load |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cpu = _sum(r, "algorithm_cpu_s")
        its = _its(r)
        judge = (f"{r['judge_s']:.2f} ({r['resim_s']:.2f}, {r['refine_s']:.2f}, {r['floquet_s']:.2f})"
                 if "judge_s" in r else "-")
        lines.append(
            f"| {r['case']} ({r['kind']}) | {_target(r)} | {r['status']} | {len(_solves(r))} ({r['intervals']}) "
            f"| {its} | {cpu:.2f} | {1e3 * cpu / max(its, 1):.0f} "
            f"| {100 * _sum(r, 'linear_solver_cpu_s') / cpu:.0f} ({100 * _factorisation(r) / cpu:.0f}, "
            f"{100 * _sum(r, 'back_solve_cpu_s') / cpu:.0f}) "
            f"| {100 * _sum(r, 'functions_cpu_s') / cpu:.0f} ({100 * _sum(r, 'hessian_cpu_s') / cpu:.0f}) "
            f"| {_sum(r, 'corrected_iterations'):.0f} | {_sum(r, 'restoration_iterations'):.0f} "
            f"| {_sum(r, 'line_search_trials'):.0f} | {judge} | {r['build_s']:.1f} | {r['loadavg']:.1f} |")
    for kind in ("solved", "failed"):
        mine = [r for r in rows if (r["status"] == "solved") == (kind == "solved")]
        if not mine:
            continue
        its = [_its(r) for r in mine]
        cpu = [_sum(r, "algorithm_cpu_s") for r in mine]
        per = [1e3 * c / max(i, 1) for c, i in zip(cpu, its)]
        kkt = [100 * _sum(r, "linear_solver_cpu_s") / c for r, c in zip(mine, cpu)]
        lines += ["", f"Typical {kind} solve (median of the {len(mine)} cases judged {kind}): "
                      f"{statistics.median(its):.0f} iterations, "
                      f"{statistics.median(cpu):.2f} IPOPT CPU s, {statistics.median(per):.0f} ms per iteration "
                      f"(range {min(per):.0f}-{max(per):.0f}), the linear solver {statistics.median(kkt):.0f} % of it."]
    return lines


_LOG = re.compile(r"^(\S+) (\S+): \S+, \d+ iterations in \d+ solves, ([\d.]+) CPU s")


def job_ratios(logs: Path | None) -> dict[tuple[str, str], tuple[float, str]]:
    """(case, variant) -> (committed / variant process CPU s of the same job, the job log's name),
    from the runs' printed lines (``job*.log`` in ``logs``; each line 'case variant: ..., X CPU s')."""
    out: dict[tuple[str, str], tuple[float, str]] = {}
    for path in sorted(logs.glob("job*.log")) if logs is not None and logs.is_dir() else []:
        cpu = {(m.group(1), m.group(2)): float(m.group(3))
               for m in map(_LOG.match, path.read_text().splitlines()) if m}
        for (case, variant), value in cpu.items():
            if variant != "committed" and (case, "committed") in cpu and value > 0:
                out[(case, variant)] = (cpu[(case, "committed")] / value, path.stem)
    return out


def _distance(a: dict, b: dict) -> float:
    if "w" not in a or "w" not in b or len(a["w"]) != len(b["w"]):
        return math.nan
    return float(np.max(np.abs(np.asarray(a["w"]) - np.asarray(b["w"]))))


def variant_lines(rows: list[dict], logs: Path | None = None) -> list[str]:
    """The variants beside the committed options, per case and in total (``logs``: the job logs
    whose same-job CPU ratios are shown beside, ``job_ratios``)."""
    same_job = job_ratios(logs)
    base = {r["case"]: r for r in rows if r["variant"] == "committed"}
    variants = sorted({r["variant"] for r in rows} - {"committed"})
    if not variants:
        return []
    lines = ["", "## IPOPT levers side by side", "",
             "Each variant adds its options to every solve of the case (`bench.gaits_nlp_split.VARIANTS`), run right "
             "after the committed options in the same process (job). The committed columns are the stored committed "
             "rows, job 4's, so for the variants of jobs 1 and 2 they come from another process; the same-job ratio "
             "beside is committed / variant process CPU s of one job (its printed lines, "
             "`results/bench/gaits_nlp_split_logs/`). abs dcost and max abs dw: against the committed optimum (the "
             "judged iterate, on its final mesh); CPU ratio = committed / variant IPOPT CPU s.", "",
             "| case | variant | status (committed) | iterations (committed) | IPOPT CPU s (committed) | CPU ratio "
             "| same-job ratio (job) | ms per iteration (committed) | cost | abs dcost | max abs dw |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    totals = {v: [0.0, 0.0, 0, 0, 0.0, 0.0] for v in variants}
    geometric = {v: [] for v in variants}
    for r in rows:
        if r["variant"] == "committed" or r["case"] not in base:
            continue
        b = base[r["case"]]
        cpu, cpu_b = _sum(r, "algorithm_cpu_s"), _sum(b, "algorithm_cpu_s")
        its, its_b = _its(r), _its(b)
        t = totals[r["variant"]]
        t[0] += cpu
        t[1] += cpu_b
        t[2] += r["status"] == b["status"]
        t[3] += 1
        t[4] = max(t[4], _distance(r, b) if r["status"] == b["status"] == "solved" else 0.0)
        t[5] = max(t[5], 1e3 * cpu / max(its, 1))
        if (r["case"], r["variant"]) in same_job:
            geometric[r["variant"]].append(math.log(same_job[(r["case"], r["variant"])][0]))
        lines.append(f"| {r['case']} ({r['kind']}) | {r['variant']} | {r['status']} ({b['status']}) | {its} ({its_b}) "
                     f"| {cpu:.2f} ({cpu_b:.2f}) | {cpu_b / cpu:.2f} | {_job(same_job, r)} "
                     f"| {1e3 * cpu / max(its, 1):.0f} "
                     f"({1e3 * cpu_b / max(its_b, 1):.0f}) | {r['cost']:.10g} | {abs(r['cost'] - b['cost']):.1e} "
                     f"| {_distance(r, b):.1e} |")
    lines += ["", "| variant | cases | same verdict | IPOPT CPU s | committed CPU s | ratio | same-job ratio, "
                  "geometric mean | largest max abs dw (solved cases) | slowest ms per iteration |",
              "|---|---|---|---|---|---|---|---|---|"]
    for v, (cpu, cpu_b, same, n, dw, slow) in totals.items():
        if n:
            mean = f"{math.exp(statistics.fmean(geometric[v])):.2f}" if geometric[v] else "-"
            lines.append(f"| {v} | {n} | {same} | {cpu:.1f} | {cpu_b:.1f} | {cpu_b / cpu:.2f} | {mean} | {dw:.1e} "
                         f"| {slow:.0f} |")
    return lines


_SOLVE = re.compile(r"IPOPT (\w+), (\d+) iterations, ([\d.]+) s")


def table_solves(table: Path) -> list[tuple[str, int, float]]:
    """(IPOPT status, iterations, wall s) of every solve the committed table's evidence lists."""
    with open(table, newline="") as f:
        return [(st, int(i), float(t)) for row in csv.DictReader(f) for st, i, t in _SOLVE.findall(row["evidence"])]


def projection_lines(rows: list[dict], table: Path) -> list[str]:
    """The committed table's solves at the CPU cost per iteration measured here."""
    solves = table_solves(table)
    if not solves or not rows:
        return []
    its = sum(i for _, i, _ in solves)
    wall = sum(t for _, _, t in solves)
    per = statistics.median(1e3 * _sum(r, "algorithm_cpu_s") / max(_its(r), 1) for r in rows)
    over = sum(t for _, _, t in solves if t > 100)
    failed = sum(i for st, i, _ in solves if st not in ("Solve_Succeeded", "Solved_To_Acceptable_Level"))
    return ["", "## What it means for the table's projected time", "",
            f"The committed table's evidence (`{table.name}`) lists {len(solves)} IPOPT solves with their times "
            f"(ladder rungs and refinements), {its} iterations, "
            f"{wall:.0f} s of the workers' wall time ({failed} of the iterations in solves that did not converge): "
            f"{1e3 * wall / its:.0f} ms per iteration under the load they ran "
            f"at ({100 * over / wall:.0f} % of the seconds in the solves over 100 s). At the median IPOPT CPU "
            f"cost per iteration measured here ({per:.0f} ms, committed options) the same iterations are "
            f"{its * per / 1e3:.0f} CPU s, {its * per / 1e3 / 2 / 60:.0f} min on 2 workers with a core each (IPOPT "
            "alone: no judge, builds or instances): the stretch from the machine's load, not the NLP, is most of "
            "the projected time; what is left is the count of iterations in failed solves."]


def _job(same_job: dict, r: dict) -> str:
    found = same_job.get((r["case"], r["variant"]))
    return "-" if found is None else f"{found[0]:.2f} ({found[1]})"


def report_markdown(rows: list[dict], table: Path | None = None, logs: Path | None = None) -> str:
    """The whole .md (``table``: the committed table.csv whose evidence the projection reads;
    ``logs``: the runs' job logs, ``job_ratios``)."""
    committed = [r for r in rows if r["variant"] == "committed"]
    threads = ", ".join(sorted({str(r.get("blas_threads", "unset")) for r in rows}))
    return "\n".join([HEAD, f"OpenBLAS threads of MUMPS in the runs (environment, or the variant's): {threads}.\n"]
                     + split_lines(committed) + variant_lines(rows, logs)
                     + (projection_lines(committed, table) if table is not None else [])) + "\n"
