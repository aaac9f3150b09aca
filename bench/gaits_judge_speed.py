"""The judge's simulations with and without a step cap, side by side on stored Kneed Walker
table optima (issue 16 item 3).

The judge used to cap the integrator's step at period / RESIM_STEPS_PER_PERIOD so that it
would not step over a brief knee-limit touch; ``ocp.simulate`` now stops at the event
functions' local minima and finds such touches itself, and the judge runs uncapped. Per
point (every ``EVERY``-th solved row of the committed table): the judge's core (one stride
from the transcription's x0, the fixed-point refinement with its sensitivity Jacobian) with
the cap and without, its wall time, the transcription error, the refined orbit's error,
the max |multiplier| and whether both took the same event sequence.

``python -m bench.gaits_judge_speed [--every N] [--count K]`` writes
results/bench/gaits_judge_speed.json and .md (single process, both variants in turn per
point, so their ratio holds under load).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from ocp.hybrid import step_layout
from ocp.stride import floquet_multipliers, held_limit_rows, polish_fixed_point, stride
from problems.common.atomic import atomic_path
from problems.gaits.judge import RESIM_STEPS_PER_PERIOD
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, stored_iterate, table_config

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "results" / "gaits" / "kneed" / "table.csv"
OUT = ROOT / "results" / "bench" / "gaits_judge_speed"
EVERY, COUNT = 40, 4


def judge_core(model, x: np.ndarray, p: np.ndarray, options: dict) -> dict:
    start = time.perf_counter()
    first = stride(model, x, p, **options)
    x0, resim, jacobian, _ = polish_fixed_point(model, x, p, held_limit_rows(model, x), first=first, **options)
    return {"wall_s": time.perf_counter() - start, "transcription_error": float(np.max(np.abs(first.x_plus - x))),
            "resim_error": float(np.max(np.abs(resim.x_plus - x0))),
            "max_multiplier": float(np.max(np.abs(floquet_multipliers(jacobian)))),
            "events": [e.kind for e in first.trajectory.events]}


def run(every: int, count: int) -> list[dict]:
    table = read_table(TABLE)
    solved = [k for k in range(len(table["status"])) if table["status"][k] == "solved"]
    rows = []
    for k in solved[::every][:count]:
        request, w = stored_iterate(TABLE.with_suffix(".warm"), table, k, table_config(table, "kneed", k))
        model = request.build_model()
        values = step_layout(step_problem(request, model, request.intervals)).unpack(w)
        p, x = np.asarray(values["P"]).ravel(), np.asarray(values["X0"])[0]
        period = float(np.asarray(values["duration"]).squeeze()) if "duration" in values else float(table["period_s"][k])
        horizon = {"t_max": 3 * period + 1.0}
        rows.append({"point": [float(table[a][k]) for a in ("speed_kmh", "step_length_m", "slope_deg")],
                     "knee_sequence": request.knee_sequence,
                     "capped": judge_core(model, x, p, {**horizon, "max_step": period / RESIM_STEPS_PER_PERIOD}),
                     "uncapped": judge_core(model, x, p, horizon), "loadavg": os.getloadavg()})
        print(rows[-1]["point"], f"{rows[-1]['capped']['wall_s']:.2f} s vs {rows[-1]['uncapped']['wall_s']:.2f} s",
              file=sys.stderr)
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["# The judge with and without a step cap (issue 16 item 3)", "",
             "`python -m bench.gaits_judge_speed` (see its docstring): one stride from the transcription's x0 and the "
             f"refinement with its sensitivity Jacobian, capped at period / {RESIM_STEPS_PER_PERIOD} and uncapped, "
             "in turn in one process.", "",
             "| km/h, m, deg | knee sequence | capped s | uncapped s | ratio | transcription error capped / uncapped "
             "| max multiplier capped / uncapped | same events | load |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        a, b = r["capped"], r["uncapped"]
        lines.append(f"| {', '.join(f'{v:g}' for v in r['point'])} | {r['knee_sequence']} | {a['wall_s']:.2f} "
                     f"| {b['wall_s']:.2f} | {a['wall_s'] / b['wall_s']:.1f} | {a['transcription_error']:.2e} / "
                     f"{b['transcription_error']:.2e} | {a['max_multiplier']:.4g} / {b['max_multiplier']:.4g} "
                     f"| {a['events'] == b['events']} | {r['loadavg'][0]:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.gaits_judge_speed", description=__doc__.split("\n\n")[0])
    parser.add_argument("--every", type=int, default=EVERY, help=f"every N-th solved row (default {EVERY})")
    parser.add_argument("--count", type=int, default=COUNT, help=f"at most K points (default {COUNT})")
    args = parser.parse_args(argv)
    if args.every < 1 or args.count < 1:
        print("error: --every and --count must be >= 1", file=sys.stderr)
        return 2
    rows = run(args.every, args.count)
    with atomic_path(OUT.with_suffix(".json")) as tmp:
        tmp.write_text(json.dumps(rows, indent=1))
    with atomic_path(OUT.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
