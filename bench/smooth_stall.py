"""Why a smoother stage stalls uncertified (issue 12 items 1 and 6): IPOPT's iterations of one
whole stage traced, with each energy term's change along every accepted step against its own
quadratic model, side by side over variants (the allocation's smoothing width, the Hessian).

``python -m bench.smooth_stall --case deepmimic_walk-global --seconds 1 --rate 30
--variants default,push=0.5`` smooths the first ``--seconds`` of the corpus case (seed 0,
:func:`problems.smooth.case_solve.build_case`) staged from the data rate up to ``--rate`` as
the smoother does (``--rate`` the data rate: one stage, with its continuation pass; only the
last stage's own solves are traced), one thread, once per variant, in this process one after the other:

* ``default``: the smoother's defaults; other variants are tokens joined by ``+``:
* ``hessian=H``: IPOPT's Hessian in every stage ("gauss-newton", the default, "exact" or
  "projected": :mod:`problems.smooth.stage`); ``polish=P``: the last stage's polish;
  ``split``: ``SmoothOptions.contact_split``;
* ``push=V``: ``ContactConstants.push_scale`` V m/s^2 (default 0.02): the softplus width of the
  unilateral projection, which also sets the friction cap's floor (1 % of it) and, times dt^2,
  is a width in the poses (22 um at 30 Hz, 1.4 um at 120 Hz for 0.02). Changes the optimum:
  a measured option, not the default.

Per IPOPT iteration of the stage (read from IPOPT's own output file, ``file_print_level`` 5):
the energy, dual infeasibility, step norm, the inertia correction lg(rg) (IPOPT's shift of
the Hessian where its inertia is wrong; '-' none), the primal step size alpha_pr and the line
search's trials. Per accepted step d (x_k -> x_k+1, from the iteration callback): the energy
change, the Gauss-Newton model's prediction g.d + d^T H_GN d / 2, and per term its actual
change against its own quadratic along d at the step's start (slope and curvature by central
differences at 1e-3 of the step): the term whose change departs most from its quadratic, and
the terms whose curvature along d is negative. At the stage's end: the exact Hessian's
negative eigenvalues (dense) and each term's curvature along the lowest eigenvector (central
differences at 1e-7). Writes ``--out`` (.json) and its .md atomically.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import tempfile
import time
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
import scipy.sparse as sp

from bench.smooth_curvature import _finite
from problems.common.atomic import atomic_path
from problems.mocap.motion import Motion
from problems.smooth import smoother
from problems.smooth.case_solve import build_case
from problems.smooth.energy import TERM_NAMES
from problems.smooth.foot_compare import cut
from problems.smooth.metrics import output_of_result, score
from problems.smooth.stage import Stage
from problems.smooth.stage_monitor import StageMonitor

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "results" / "bench" / "smooth_stall.json"
ROW = re.compile(r"^\s*(\d+)r?\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+([-+.\deE]+)([a-zA-Z]?)\s+(\d+)\s*$")
MICRO = 1e-3
"""Fraction of a step at which a term's slope and curvature along it are differenced."""


def options_of(variant: str) -> smoother.SmoothOptions:
    """The smoother's options of a variant name (module docstring): ``default`` or tokens joined
    by ``+``; ValueError for another."""
    options = smoother.SmoothOptions(threads=1)
    if variant == "default":
        return options
    for token in variant.split("+"):
        name, _, value = token.partition("=")
        if name == "push" and value:
            options = replace(options, contact=replace(options.contact, push_scale=float(value)))
        elif name == "hessian" and value:
            options = replace(options, hessian=value)
        elif name == "polish" and value:
            options = replace(options, polish=value)
        elif name == "split" and not value:
            options = replace(options, contact_split=True)
        else:
            raise ValueError(f"unknown variant token {token!r} (push=V, hessian=H, polish=P, split)")
    return replace(options)


def ipopt_rows(text: str) -> list[dict]:
    """IPOPT's iteration table rows of an output file (``file_print_level`` >= 5)."""
    rows = []
    for line in text.splitlines():
        m = ROW.match(line)
        if m is None or not line.lstrip()[0].isdigit():
            continue
        it, obj, _, inf_du, _, dnorm, rg, _, alpha, _, ls = m.groups()
        rows.append({"iter": int(it), "objective": float(obj), "inf_du": float(inf_du), "step_norm": float(dnorm),
                     "lg_rg": None if rg == "-" else float(rg), "alpha_pr": float(alpha), "ls": int(ls)})
    return rows


@contextmanager
def traced(log_dir: Path) -> Iterator[list[dict]]:
    """Within the block, every certifying (last) stage the smoother builds writes IPOPT's output
    to a file, and each of its solves is recorded: {"stage", "p", "lower", "upper", "iterates":
    [(energy, x)], "ipopt": rows}. The smoother's ``Stage`` and ``_solve`` and the monitor's
    ``eval`` are wrapped for the block and put back after it (this process only)."""
    solves: list[dict] = []
    make, solve, watch = smoother.Stage, smoother._solve, StageMonitor.eval
    current: dict = {}

    def stage_factory(*args, **kwargs):
        if kwargs.get("certify"):
            path = log_dir / f"ipopt_{len(solves)}_{time.monotonic_ns()}.txt"
            kwargs["ipopt"] = {"output_file": str(path), "file_print_level": 5}
            stage = make(*args, **kwargs)
            stage.trace_file = path
            return stage
        return make(*args, **kwargs)

    def eval_recording(self, arg):
        if self.context is not None and current.get("stage") is self._stage:
            current["iterates"].append((float(arg[1]), np.asarray(arg[0]).ravel().copy()))
        return watch(self, arg)

    def solve_recording(stage, q, theta, p, lower, upper):
        if not hasattr(stage, "trace_file"):
            return solve(stage, q, theta, p, lower, upper)
        current.clear()
        current.update(stage=stage, p=p, lower=lower, upper=upper, iterates=[])
        solution = solve(stage, q, theta, p, lower, upper)
        current["ipopt"] = ipopt_rows(stage.trace_file.read_text()) if stage.trace_file.exists() else []
        solves.append(dict(current))
        return solution

    smoother.Stage, smoother._solve, StageMonitor.eval = stage_factory, solve_recording, eval_recording
    try:
        yield solves
    finally:
        smoother.Stage, smoother._solve, StageMonitor.eval = make, solve, watch


def _gn_quadratic(stage: Stage, x: np.ndarray, p: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """(g.d, d^T H_GN d) at x."""
    _, g = stage.value_and_gradient(x, p)
    s = stage.assembly.sparsity
    upper = sp.csc_matrix((stage.hessian_nonzeros(x, p, exact="gauss-newton"), s.row(), s.colind()),
                          shape=(stage.n_x,) * 2)
    Hd = upper @ d + upper.T @ d - upper.diagonal() * d
    return float(g @ d), float(d @ Hd)


def _terms(stage: Stage, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    t = stage.terms(x, p)
    return np.array([t[k] for k in TERM_NAMES])


def steps(record: dict) -> list[dict]:
    """Per accepted step of one traced solve (module docstring)."""
    stage, p, its = record["stage"], record["p"], record["iterates"]
    rows = []
    for k in range(len(its) - 1):
        x0, x1 = its[k][1], its[k + 1][1]
        d = x1 - x0
        if not np.any(d):
            continue
        e0, e1 = _terms(stage, x0, p), _terms(stage, x1, p)
        ep, em = _terms(stage, x0 + MICRO * d, p), _terms(stage, x0 - MICRO * d, p)
        slope = (ep - em) / (2 * MICRO)
        curvature = (ep + em - 2 * e0) / MICRO**2
        actual = e1 - e0
        departure = actual - (slope + 0.5 * curvature)
        gd, dHd = _gn_quadratic(stage, x0, p, d)
        worst = int(np.argmax(np.abs(departure)))
        rows.append({"from": k, "energy": float(e0.sum()), "change": float(actual.sum()),
                     "gn_predicted": gd + 0.5 * dHd, "step_max": float(np.abs(d).max()),
                     "worst_term": TERM_NAMES[worst], "worst_change": float(actual[worst]),
                     "worst_quadratic": float(slope[worst] + 0.5 * curvature[worst]),
                     "negative_curvature": {TERM_NAMES[i]: float(curvature[i]) for i in np.flatnonzero(curvature < 0)
                                            if curvature[i] < -1e-6 * max(1.0, abs(e0.sum()))}})
    return rows


def end_point(record: dict) -> dict:
    """The exact Hessian's negative part at the last iterate (module docstring)."""
    stage, p = record["stage"], record["p"]
    lbx, ubx = stage.bounds(record["lower"], record["upper"])
    x = np.clip(record["iterates"][-1][1], lbx, ubx)
    _, g = stage.value_and_gradient(x, p)
    held = ((x <= lbx + 1e-9) & (g > 0)) | ((x >= ubx - 1e-9) & (g < 0)) | (lbx >= ubx)
    free = np.flatnonzero(~held)
    s = stage.assembly.sparsity
    upper = sp.csc_matrix((stage.hessian_nonzeros(x, p, exact="exact"), s.row(), s.colind()), shape=(stage.n_x,) * 2)
    H = (upper + sp.triu(upper, 1).T).toarray()[np.ix_(free, free)]
    w, V = np.linalg.eigh(H)
    v = np.zeros(stage.n_x)
    v[free] = V[:, 0]
    h = 1e-7
    e0, ep, em = _terms(stage, x, p), _terms(stage, x + h * v, p), _terms(stage, x - h * v, p)
    curv = (ep + em - 2 * e0) / h**2
    n_q = stage.body.n_q
    top = np.argsort(-np.abs(v))[:4]
    return {"negative": int((w < 0).sum()), "lowest": w[:5].tolist(),
            "term_curvature_along_lowest": {k: float(c) for k, c in zip(TERM_NAMES, curv) if abs(c) > 1e-3},
            "lowest_direction": [f"frame {i // n_q} {stage.body.q_names[i % n_q]} {v[i]:+.2f}" if i < n_q * stage.T
                                 else f"theta[{i - n_q * stage.T}] {v[i]:+.2f}" for i in top]}


def run_variant(variant: str, motion: Motion, root_relative: bool, rate: float) -> dict:
    """One variant at one stage of ``rate`` Hz: the smoother's result, its metrics on the cut, and the traces."""
    options = replace(options_of(variant), rate_hz=rate)
    lines: list[str] = []
    with tempfile.TemporaryDirectory() as tmp, traced(Path(tmp)) as solves:
        start, cpu = time.perf_counter(), time.process_time()
        result = smoother.smooth_motion(motion, options, progress=lines.append)
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        traces = [{"ipopt": r["ipopt"], "steps": steps(r)} for r in solves]
        end = end_point(solves[-1]) if solves and solves[-1]["iterates"] else None
    row = score(output_of_result(result, motion), motion, root_relative)
    last = result.stages[-1]
    return {"variant": variant, "status": result.status, "reason": result.reason, "wall_s": wall, "cpu_s": cpu,
            "progress": lines, "iterations": last.iterations, "stage_status": last.solver_status,
            "energy": last.objective, "remaining": last.remaining_decrease, "solves": traces, "end": end,
            "metrics": {k: float(row[k]) for k in ("mpjpe_mm", "accel_mm", "skate_sole_mm", "penetration_sole_mm",
                                                   "float_sole_mm", "ground_angle_deg", "root_force_pct")
                        if k in row}}


def markdown(r: dict) -> str:
    """The .md of a record (``main``)."""
    lines = [f"# Why a stage stalls uncertified (`{r['command']}`)", "",
             f"Code {r['code']}; {r['case']} cut to {r['seconds']:g} s, staged to {r['rate']:g} Hz (the last "
             f"stage's own solves traced), one thread; load {r['load'][0]:.1f} -> "
             f"{r['load'][1]:.1f} (the machine shared: CPU s are the measure).", "",
             "| variant | status | stage | iterations | energy | exact decrement | CPU s | wall s | MPJPE mm | accel | "
             "skate mm | float mm | ground deg |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for v in r["variants"]:
        m = v["metrics"]
        lines.append(f"| {v['variant']} | {v['status']} | {v['stage_status']} | {v['iterations']} | {v['energy']:.6g} | "
                     f"{v['remaining']:.3g} | {v['cpu_s']:.1f} | {v['wall_s']:.1f} | {m.get('mpjpe_mm', float('nan')):.2f} | "
                     f"{m.get('accel_mm', float('nan')):.2f} | {m.get('skate_sole_mm', float('nan')):.2f} | "
                     f"{m.get('float_sole_mm', float('nan')):.2f} | {m.get('ground_angle_deg', float('nan')):.2f} |")
    for v in r["variants"]:
        lines += ["", f"## {v['variant']}", ""] + ["    " + line for line in v["progress"]]
        for n, trace in enumerate(v["solves"]):
            by_iter = {row["iter"]: row for row in trace["ipopt"]}
            lines += ["", f"Solve {n + 1} of the stage: per iteration IPOPT's energy, inf_du, ||d||, lg(rg) (inertia "
                      "correction), alpha_pr, line-search trials; the accepted step's energy change against the "
                      "Gauss-Newton prediction, the largest |step| (unknowns' units), the term departing most from "
                      "its own quadratic along the step (actual / quadratic change), terms curving down along it.", "",
                      "| iter | energy | inf_du | d | lg(rg) | alpha_pr | ls | change | GN predicted | max step | "
                      "worst term: actual / quadratic | negative curvature along d |", "|" + "---|" * 12]
            for s in trace["steps"]:
                i = by_iter.get(s["from"] + 1, {})
                neg = ", ".join(f"{k} {c:.3g}" for k, c in s["negative_curvature"].items()) or "-"
                rg = i.get("lg_rg")
                lines.append(f"| {s['from'] + 1} | {s['energy']:.6g} | {i.get('inf_du', float('nan')):.2g} | "
                             f"{i.get('step_norm', float('nan')):.2g} | {'-' if rg is None else f'{rg:.1f}'} | "
                             f"{i.get('alpha_pr', float('nan')):.3g} | {i.get('ls', '')} | {s['change']:+.4g} | "
                             f"{s['gn_predicted']:+.4g} | {s['step_max']:.2g} | {s['worst_term']}: "
                             f"{s['worst_change']:+.4g} / {s['worst_quadratic']:+.4g} | {neg} |")
        e = v["end"]
        if e is not None:
            lines += ["", f"End point: the exact Hessian has {e['negative']} negative eigenvalues (lowest "
                      + ", ".join(f"{w:.3g}" for w in e["lowest"]) + "); lowest eigenvector "
                      + ", ".join(e["lowest_direction"]) + "; each term's curvature along it (1e-7): "
                      + ", ".join(f"{k} {c:.3g}" for k, c in e["term_curvature_along_lowest"].items()) + "."]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring): writes the json and markdown after every variant; exit 0
    (2 for a bad argument)."""
    ap = argparse.ArgumentParser(prog="python -m bench.smooth_stall", description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="deepmimic_walk-global", help="corpus case, seed 0 (default %(default)s)")
    ap.add_argument("--seconds", type=float, default=1.0, help="the case's first seconds (default %(default)s)")
    ap.add_argument("--rate", type=float, default=30.0, help="the one stage's rate, Hz (default %(default)s)")
    ap.add_argument("--variants", default="default,push=0.5", help="comma-separated (default %(default)s)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    variants = [v for v in args.variants.split(",") if v]
    try:
        for v in variants:
            options_of(v)
        clip = build_case(args.case)
    except ValueError as exc:
        ap.error(str(exc))
    if not (args.seconds > 0 and args.rate > 0):
        ap.error("--seconds and --rate must be positive")
    motion = cut(clip.motion, args.seconds)
    r = {"command": f"python -m bench.smooth_stall --case {args.case} --seconds {args.seconds:g} --rate {args.rate:g} "
                    f"--variants {','.join(variants)}", "case": args.case, "seconds": args.seconds, "rate": args.rate,
         "code": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                                text=True).stdout.strip(),
         "load": [float(Path("/proc/loadavg").read_text().split()[0])] * 2, "variants": []}
    for v in variants:
        r["variants"].append(run_variant(v, motion, clip.root_relative, args.rate))
        r["load"][1] = float(Path("/proc/loadavg").read_text().split()[0])
        with atomic_path(args.out) as tmp:
            tmp.write_text(json.dumps(_finite(r), indent=1, allow_nan=False) + "\n")
        with atomic_path(args.out.with_suffix(".md")) as tmp:
            tmp.write_text(markdown(r))
    print(markdown(r))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
