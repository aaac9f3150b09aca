"""Why the slow downhill rows that do not walk even with the dampers relaxed fail (issue 16
item 2: the physical reason in numbers): the relaxed chain of ``bench.gaits_chain`` is run
again to each such row (same seed, rungs, bounds and refinements), and the optimum the judge
rejected there is examined on its final mesh:

* the exact flow from the transcription's first state (``bench.gaits_exact_diagnose.diagnose``):
  its events (knee strikes, releases, heel strike; s) beside the transcription's phase ends,
  the least swing-foot clearance (m) and knee-limit distance (rad) at the collocation points
  and between them (the method's interpolant);
* what presses on the optimum (``bench.gaits_uphill._binding``): per constraint kind the
  active rows and the largest |multiplier|, and the controls on a bound;
* the state the flow reaches at its first event that the transcription does not have.

``python -m bench.gaits_chain_why [--rows 3.5,0.7,-4.3 ...]`` writes
results/bench/gaits_chain_why.json and .md (wall times of a shared machine).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path
from unittest import mock


from bench import gaits_chain
from bench.gaits_exact_diagnose import diagnose
from bench.gaits_reach import code_version
from bench.gaits_uphill import _binding
from problems.common.atomic import atomic_path

OUT = Path(__file__).resolve().parents[1] / "results" / "bench" / "gaits_chain_why"
ROWS = {(3.5, 0.7, -4.3): "r-4.3_0.7", (3.5, 0.6, -4.3): "r-4.3_0.6", (3.0, 0.6, -4.3): "r-4.3_0.6",
        (3.0, 0.9, -2.15): "r-2.15_0.9"}
"""The rows ``results/bench/gaits_chain.md`` lists as not walking relaxed, and their chain."""


def examine(request, gait) -> dict:
    """The judged optimum's exact-flow diagnosis and what presses on it (module doc)."""
    model = request.build_model()
    out = dict(verdict=gait.status, reason=gait.reason, intervals=gait.problem.intervals,
               transcription_error=gait.transcription_error, cost=float(gait.solution.cost),
               controls={k: float(v) for k, v in gait.controls.items()})
    out["diagnosis"] = diagnose(model, gait.problem, gait.solution)
    pressed = _binding(gait.request, gait.solution, gaits_chain.RELAXED)
    out["constraints"] = {k: v for k, v in pressed["constraints"].items() if v["active"]}
    out["controls_at_bounds"] = pressed["controls_at_bounds"]
    return out


def run(rows: list[tuple[float, float, float]]) -> dict:
    """Each needed chain once, its judged optima at the asked rows examined."""
    found: dict = {}
    verdict = gaits_chain.relaxed_verdict

    def capture(request, solution, solvers, bounds=gaits_chain.RELAXED):
        out, gait = verdict(request, solution, solvers, bounds)
        point = (request.speed_kmh, request.step_length, request.slope_deg)
        if point in rows and bounds == gaits_chain.RELAXED:
            found[point] = examine(request, gait)
            print(f"{point}: {gait.status}, transcription {gait.transcription_error:.2g}", file=sys.stderr, flush=True)
        return out, gait

    with mock.patch.object(gaits_chain, "relaxed_verdict", capture):
        for part in dict.fromkeys(ROWS[r] for r in rows):
            gaits_chain.run_chain(part, math.inf, lambda part: None, deep=0, raise_bounds=False)
    return dict(code=code_version(), loadavg=list(os.getloadavg()),
                rows={",".join(f"{v:g}" for v in k): v for k, v in found.items()})


PHASES = {(True, False): "stance knee locked, swing knee free", (True, True): "both knees locked",
          (False, True): "stance knee free, swing knee locked", (False, False): "both knees free"}
"""Kneed Walker phase names by (stance, swing) knee limit held."""


def reason(r: dict) -> str:
    """One line: what presses hardest, where the exact flow leaves the transcription (the
    first phase end with a state error over the judge's 1e-4, or a heel strike the
    transcription does not have) and how fast errors grow there."""
    d = r["diagnosis"]
    names = [PHASES[tuple(p)] for p in d["phase_locked"]]
    kind, top = max(((k, v["max_multiplier"]) for k, v in r["constraints"].items()
                     if v["max_multiplier"] is not None), key=lambda kv: kv[1])
    clear = d["least_between_points"].get("clearance")
    text = f"{kind} pressed hardest (multiplier magnitude {top:.3g}); least swing-foot clearance {clear[0]:.2g} m at " \
           f"{clear[1]:.3f} s"
    events = [] if isinstance(d["flow_events"], str) else d["flow_events"]
    strike = next((t for t, k in events if k == "heel_strike"), None)
    ends = d["phase_ends"]
    if strike is not None and strike < ends[-2]:
        i = next(k for k, t in enumerate(ends) if strike <= t)
        return (f"{text}; the exact flow's swing foot strikes the ground at {strike:.4f} s, in phase {i} "
                f"({names[i]}), ending the step there instead of at {ends[-1]:.4f} s")
    errors = d.get("error_at_phase_ends", [])
    i = next((k for k, e in enumerate(errors) if e > 1e-4), None)
    if i is not None:
        text += (f"; the exact flow leaves the transcription in phase {i} ({names[i]}: state error "
                 f"{errors[i - 1] if i else 0:.2g} at its start, {errors[i]:.2g} at its end, error growth "
                 f"{d['growth_per_phase'][i]:.1f}/s there)")
    worst = max(range(len(names)), key=lambda k: d["growth_per_phase"][k])
    growth = d["growth_per_phase"][worst]
    return (f"{text}; errors grow fastest in phase {worst} ({names[worst]}, {growth:.1f}/s); "
            + (f"heel strike at {strike:.4f} s instead of {ends[-1]:.4f} s" if strike is not None
               else "no heel strike"))


def markdown(report: dict) -> str:
    """The .md: per row the flow's events against the phase ends and what presses."""
    lines = ["# Why the slow downhill rows do not walk even relaxed (issue 16 item 2)", "",
             f"`python -m bench.gaits_chain_why` (code {report['code']}, load {report['loadavg'][0]:.1f}): the "
             "relaxed chains of `bench.gaits_chain` run again to each row; the optimum the judge rejected there, on "
             "its final mesh. Events and phase ends in s from the step's start; clearance in m, knee-limit distance "
             "in rad (limit 0 the stance knee, 1 the swing knee); multipliers of the NLP's scaled rows.", ""]
    for name, r in report["rows"].items():
        d = r["diagnosis"]
        events = d["flow_events"] if isinstance(d["flow_events"], str) else ", ".join(
            f"{k} {t:.4f}" for t, k in d["flow_events"])
        pressed = "; ".join(f"{k}: {v['active']} active, max {v['max_multiplier']:.3g}"
                            for k, v in r["constraints"].items() if v["max_multiplier"] is not None)
        bounds = ", ".join(f"{k}={v['value']:.3g} ({v['bound']}, {v['multiplier']:.2g})"
                           for k, v in r["controls_at_bounds"].items())
        lines += [f"## {name} km/h, m, deg: {r['verdict']} on {r['intervals']} intervals, transcription error "
                  f"{r['transcription_error']:.3g}, cost {r['cost']:.4g}", "",
                  f"- phase ends (transcription, locked limits per phase {d['phase_locked']}): "
                  + ", ".join(f"{t:.4f}" for t in d["phase_ends"]),
                  f"- exact flow from its first state: {events}"
                  + (f"; error at the phase ends {', '.join(f'{e:.2g}' for e in d['error_at_phase_ends'])}"
                     if "error_at_phase_ends" in d else ""),
                  "- least at the collocation points: " + ", ".join(
                      f"{k} {v[0]:.3g} at {v[1]:.4f}" for k, v in d["least_at_points"].items()),
                  "- least between them: " + ", ".join(
                      f"{k} {v[0]:.3g} at {v[1]:.4f}" for k, v in d["least_between_points"].items()),
                  f"- growth of a state error per phase (1/s): {d['growth_per_phase']}; with the stance knee's "
                  f"gains 0: {d['growth_per_phase_stance_knee_gains_0']}",
                  f"- active constraints: {pressed}", f"- controls on a bound: {bounds or 'none'}", ""]
    lines += ["## Per row", "",
              "In every row the optimum grazes the ground with the swing foot mid-swing (the clearance rows active "
              "between the knee strike and the release, the foot less than a micrometre under the ground between the "
              "collocation points): where the exact flow's foot meets the ground there the step ends early; "
              "elsewhere the exact flow leaves the transcription in that phase although errors grow slowly in it, "
              "and the phase with the stance knee free amplifies them fastest.", "",
              "| km/h, m, deg | reason |", "|---|---|"]
    lines += [f"| {name} | {reason(r)} |" for name, r in report["rows"].items()]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_chain_why", description=__doc__.split("\n\n")[0])
    p.add_argument("--rows", nargs="*", default=[",".join(f"{v:g}" for v in r) for r in ROWS],
                   help="rows KMH,M,DEG (default: all four)")
    p.add_argument("--report", action="store_true",
                   help="only write the reasons into the stored .json and the .md from it")
    args = p.parse_args(argv)
    json_path, md_path = OUT.with_suffix(".json"), OUT.with_suffix(".md")
    if not args.report:
        try:
            rows = [tuple(float(v) for v in r.split(",")) for r in args.rows]
        except ValueError:
            rows = []
        if not rows or any(r not in ROWS for r in rows):
            print(f"error: rows from {', '.join(','.join(f'{v:g}' for v in r) for r in ROWS)}", file=sys.stderr)
            return 2
        report = run(rows)
    else:
        report = json.loads(json_path.read_text())
    for r in report["rows"].values():
        r["reason"] = reason(r)
    with atomic_path(json_path) as tmp:
        tmp.write_text(json.dumps(report, indent=1, default=float) + "\n")
    with atomic_path(md_path) as tmp:
        tmp.write_text(markdown(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
