"""Which controller element makes the Kneed Walker gaits' multipliers large (issue 16 item
5): the solved orbits of ``bench.gaits_passing`` with one gain changed at a time, the
cycle re-found from the orbit's first state by the judge's chord-Newton on the exact
stride map (``ocp.stride.polish_fixed_point``: sensitivity Jacobian, steps that lower the
residual only; controls otherwise fixed, so speed and step length drift a little,
reported), and its max |Floquet multiplier| by the integrator's sensitivities beside the
orbit's own.

Probes (``PROBES``): the released stance knee given a damper (dK1 = 0.1 N m s/rad per kg,
the optima's is ~0), the torso's damper doubled (at least 0.1), the torso's spring x1.5.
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

from ocp.stride import NoHeelStrike, floquet_multipliers, held_limit_rows, polish_fixed_point, stride_jacobian
from problems.common.atomic import atomic_path
from problems.gaits.limit_cycles import SHOOTING_TOL
from problems.gaits.request import GaitRequest

ROOT = Path(__file__).resolve().parents[1]
SOURCE = ROOT / "results" / "bench" / "gaits_passing.json"
PROBES = (("stance-knee damper dK1 = 0.1", lambda c: {**c, "dK1": 0.1}),
          ("torso damper dTo x2 (>= 0.1)", lambda c: {**c, "dTo": max(2 * c["dTo"], 0.1)}),
          ("torso spring kTo x1.5", lambda c: {**c, "kTo": 1.5 * c["kTo"]}))


def probe(row: dict) -> dict:
    """The probes of one solved ``bench.gaits_passing`` row (see the module docstring)."""
    v, m, d = row["point"]
    model = GaitRequest(model="kneed", speed_kmh=v, step_length=m, slope_deg=d).build_model()
    x0 = np.asarray(row["x0"], float)
    options = dict(t_max=3 * row["period_s"] + 1.0)
    out = dict(point=row["point"], variant=row["variant"], max_floquet=row.get("floquet_sensitivity"),
               cost=row["cost"], probes=[])
    for name, change in PROBES:
        controls = change(row["controls"])
        p = model.control_vector(controls)
        entry: dict = dict(probe=name)
        t0 = time.perf_counter()
        try:
            x, s, _, _ = polish_fixed_point(model, x0, p, held_limit_rows(model, x0), **options)
            residual = float(np.max(np.abs(s.x_plus - x)))
            if residual > SHOOTING_TOL:
                entry["reason"] = f"no cycle nearby (residual {residual:.2g})"
            else:
                jac = stride_jacobian(model, x, p, constraints=held_limit_rows(model, x), method="sensitivity",
                                      **options)
                entry.update(max_floquet=float(np.max(np.abs(floquet_multipliers(jac)))),
                             speed_kmh=3.6 * s.step_length / s.period, step_length_m=s.step_length)
        except (NoHeelStrike, RuntimeError, np.linalg.LinAlgError) as exc:
            entry["reason"] = f"no cycle ({exc})"
        entry["seconds"] = round(time.perf_counter() - t0, 2)
        out["probes"].append(entry)
    return out


def markdown(rows: list[dict], commands: list[dict]) -> str:
    names = [n for n, _ in PROBES]
    lines = ["# Which gain makes the multipliers large: one gain changed, cycle re-found", "",
             "Commands (see `bench/gaits_passing_gains.py`; the machine shared):", ""]
    lines += [f"- `{c['command']}` (load {c['loadavg'][0]:.1f})" for c in commands]
    lines += ["", "Max |Floquet multiplier| (integrator sensitivities) of the orbit and of its re-found cycle per "
              "probe (speed km/h, step m of that cycle).", "",
              "| km/h, m, deg | variant | orbit | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
    for r in rows:
        v, m, d = r["point"]
        cells = []
        for e in r["probes"]:
            cells.append(f"{e['max_floquet']:.3g} ({e['speed_kmh']:.2f}, {e['step_length_m']:.3f})"
                         if "max_floquet" in e else e["reason"][:40])
        lines.append(f"| {v:g}, {m:g}, {d:g} | {r['variant']} | {_g(r['max_floquet'])} | " + " | ".join(cells) + " |")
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
    return "-" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_passing_gains", description=__doc__.split("\n\n")[0])
    p.add_argument("--variant", action="append", help="only rows of this variant (repeatable; default all)")
    p.add_argument("--source", type=Path, default=SOURCE)
    p.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "gaits_passing_gains.json")
    args = p.parse_args(argv)
    if not args.source.exists():
        print(f"error: {args.source} does not exist (run python -m bench.gaits_passing first)", file=sys.stderr)
        return 2
    source = [r for r in json.loads(args.source.read_text())["rows"]
              if r.get("verdict") == "solved" and "x0" in r and (not args.variant or r["variant"] in args.variant)]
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
