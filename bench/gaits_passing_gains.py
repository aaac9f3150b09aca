"""Which controller element makes the Kneed Walker gaits' multipliers large (issue 16 item
5): the solved orbits of ``bench.gaits_passing`` with one gain changed at a time, the
cycle re-found from the orbit's first state by Newton's method on the exact stride map
(``problems.gaits.limit_cycles.newton_cycle``, central differences; the judge's chord-Newton
with the sensitivity Jacobian stalls at 6e-4 at 5 km/h 0.6 m level, a kinked map), followed
over 1, 2 or 3 equal gain steps (``STEPS``; controls otherwise fixed, so speed and step length drift a little,
reported), and its max |Floquet multiplier| by the integrator's sensitivities and the
growth of an iterated 1e-6 perturbation beside the orbit's own.

Probes (``PROBES``): the same damping added to the released stance knee and to the torso
(+0.02 N m s/rad per kg; the optima's dK1 and dTo are mostly ~0), the torso's spring +10 %
(larger changes leave no cycle near these: dTo x2 or kTo x1.5 at 5 km/h 0.6 m level).
A probe that lowers the multiplier a lot is the lever; one that leaves it is not the cause.

``python -m bench.gaits_passing_gains [--variant V ...]`` reads results/bench/gaits_passing.json
and writes results/bench/gaits_passing_gains.json and .md (rows merged by point and variant).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from bench.gaits_uphill_energy import parse_point
from ocp.stride import NoHeelStrike, floquet_multipliers, held_limit_rows, stride_jacobian
from problems.common.atomic import atomic_path
from problems.gaits.floquet_check import power_iteration
from problems.gaits.limit_cycles import SHOOTING_TOL, newton_cycle
from problems.gaits.request import GaitRequest

ROOT = Path(__file__).resolve().parents[1]
STEPS = (1, 2, 3)
"""Gain steps of the continuations from the orbit's controls to a probe's, tried in turn
(Newton on these kinked maps misses some cycles from one start and finds them from another)."""
SOURCE = ROOT / "results" / "bench" / "gaits_passing.json"
PROBES = (("stance-knee damper dK1 + 0.02", lambda c: {**c, "dK1": c["dK1"] + 0.02}),
          ("torso damper dTo + 0.02", lambda c: {**c, "dTo": c["dTo"] + 0.02}),
          ("torso spring kTo x1.1", lambda c: {**c, "kTo": 1.1 * c["kTo"]}))


def _growth(model, x: np.ndarray, p: np.ndarray, options: dict) -> float:
    """Growth per step of a 1e-6 perturbation iterated under the exact stride map
    (``problems.gaits.floquet_check.power_iteration``, 15 steps): no Jacobian needed."""
    return float(power_iteration(model, x, p, size=1e-6, iterations=15, **options)["estimate"])


def probe(row: dict) -> dict:
    """The probes of one solved ``bench.gaits_passing`` row (see the module docstring)."""
    v, m, d = row["point"]
    model = GaitRequest(model="kneed", speed_kmh=v, step_length=m, slope_deg=d).build_model()
    x0 = np.asarray(row["x0"], float)
    options = dict(t_max=3 * row["period_s"] + 1.0)
    out = dict(point=row["point"], variant=row["variant"], max_floquet=row.get("floquet_sensitivity"),
               growth=_growth(model, x0, model.control_vector(row["controls"]), options), cost=row["cost"], probes=[])
    base = model.control_vector(row["controls"])
    for name, change in PROBES:
        target = model.control_vector(change(row["controls"]))
        entry: dict = dict(probe=name, reached=0.0)
        t0 = time.perf_counter()
        for steps in STEPS:                       # continuation in 1, 2, 3 gain steps until the cycle is followed
            x, entry["reached"], entry["steps"] = x0, 0.0, steps
            for k in range(1, steps + 1):
                p = base + (target - base) * k / steps
                try:
                    trial, s, residual = newton_cycle(model, x, p, **options)
                except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
                    entry["reason"] = f"no cycle at {k}/{steps} of the change ({exc})"
                    break
                if residual > SHOOTING_TOL:
                    entry["reason"] = f"no cycle nearby at {k}/{steps} of the change (residual {residual:.2g})"
                    break
                x, entry["reached"] = trial, k / steps
            if entry["reached"] == 1.0:
                entry.pop("reason", None)
                break
        if entry["reached"] == 1.0:
            try:
                jac = stride_jacobian(model, x, target, constraints=held_limit_rows(model, x), method="sensitivity",
                                      **options)
                entry.update(max_floquet=float(np.max(np.abs(floquet_multipliers(jac)))),
                             growth=_growth(model, x, target, options),
                             speed_kmh=3.6 * s.step_length / s.period, step_length_m=s.step_length)
            except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
                entry["reason"] = f"no multipliers ({exc})"
        entry["seconds"] = round(time.perf_counter() - t0, 2)
        out["probes"].append(entry)
    return out


def markdown(rows: list[dict], commands: list[dict]) -> str:
    """The report of ``probe``'s rows (``commands``: each run's command line and load average): per orbit its
    max |Floquet multiplier| and growth and those of each probe's re-found cycle, then per probe the totals."""
    names = [n for n, _ in PROBES]
    lines = ["# Which gain makes the multipliers large: one gain changed, cycle re-found", "",
             "Commands (see `bench/gaits_passing_gains.py`; the machine shared):", ""]
    lines += [f"- `{c['command']}` (load {c['loadavg'][0]:.1f})" for c in commands]
    lines += ["", "Max |Floquet multiplier| (integrator sensitivities) / growth per step of an iterated 1e-6 "
              "perturbation, of the orbit and of its re-found cycle per probe (speed km/h, step m of that cycle).", "",
              "| km/h, m, deg | variant | orbit | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
    for r in rows:
        v, m, d = r["point"]
        cells = []
        for e in r["probes"]:
            cells.append(f"{e['max_floquet']:.3g} / {e['growth']:.3g} ({e['speed_kmh']:.2f}, {e['step_length_m']:.3f})"
                         if "max_floquet" in e else e["reason"][:40])
        lines.append(f"| {v:g}, {m:g}, {d:g} | {r['variant']} | {_g(r['max_floquet'])} / {_g(r['growth'])} | "
                     + " | ".join(cells) + " |")
    lines += ["", "| variant | probe | cycles found | median ratio of max abs multiplier to the orbit's | "
              "stable after / before |", "|---|---|---|---|---|"]
    for variant in dict.fromkeys(r["variant"] for r in rows):
        part = [r for r in rows if r["variant"] == variant and r["max_floquet"] is not None]
        for k, name in enumerate(names):
            found = [(r["probes"][k]["max_floquet"], r["max_floquet"]) for r in part if "max_floquet" in r["probes"][k]]
            ratio = float(np.median([a / b for a, b in found])) if found else math.nan
            lines.append(f"| {variant} | {name} | {len(found)} of {len(part)} | {_g(ratio, '.3g')} | "
                         f"{sum(a < 1 for a, _ in found)} / {sum(b < 1 for _, b in found)} |")
    return "\n".join(lines) + "\n"


def _g(value, spec: str = ".3g") -> str:
    """``value`` formatted with ``spec``; '-' for None or NaN."""
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def main(argv=None) -> int:
    """The command line (module docstring): probe the solved rows of ``--source`` into ``--out`` (.json, .md)."""
    p = argparse.ArgumentParser(prog="python -m bench.gaits_passing_gains", description=__doc__.split("\n\n")[0])
    p.add_argument("--variant", action="append", help="only rows of this variant (repeatable; default all)")
    p.add_argument("--point", action="append", type=parse_point, help="only this KMH,M,DEG (repeatable)")
    p.add_argument("--source", type=Path, default=SOURCE)
    p.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "gaits_passing_gains.json")
    args = p.parse_args(argv)
    if not args.source.exists():
        print(f"error: {args.source} does not exist (run python -m bench.gaits_passing first)", file=sys.stderr)
        return 2
    source = [r for r in json.loads(args.source.read_text())["rows"]
              if r.get("verdict") == "solved" and "x0" in r and (not args.variant or r["variant"] in args.variant)
              and (not args.point or tuple(r["point"]) in args.point)]
    old = json.loads(args.out.read_text()) if args.out.exists() else dict(commands=[], rows=[])
    commands = old["commands"] + [dict(command=" ".join(["python -m bench.gaits_passing_gains", *(argv or sys.argv[1:])]),
                                       loadavg=os.getloadavg())]
    rows: list[dict] = []
    for row in source:
        rows.append(probe(row))
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
        fresh = {(tuple(r["point"]), r["variant"]) for r in rows}
        merged = [r for r in old["rows"] if (tuple(r["point"]), r["variant"]) not in fresh] + rows
        merged.sort(key=lambda r: (r["point"][2], r["point"][0], r["point"][1], r["variant"]))
        with atomic_path(args.out) as tmp:
            Path(tmp).write_text(json.dumps(dict(commands=commands, rows=merged), indent=1) + "\n")
        with atomic_path(args.out.with_suffix(".md")) as tmp:
            Path(tmp).write_text(markdown(merged, commands))
    return 0


if __name__ == "__main__":
    sys.exit(main())
