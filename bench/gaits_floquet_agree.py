"""Floquet multipliers of table gaits by two methods that must agree (issue 16
item 5): the integrator's sensitivities (variational equations and saltation matrices,
``ocp.stride.stride_jacobian(method='sensitivity')``, one simulation) against the stride
map itself, by finite differences of re-simulations (forward, backward, central) and by
iterating it from a small perturbation (``problems.gaits.floquet_check``: no Jacobian at
all, the growth per step of what a perturbed walker does).

Per point (a solved point of the committed Anthropomorphic or Kneed Walker table): the
exact cycle by Newton's method from the table's transcription x0 (central
differences, ``problems.gaits.limit_cycles.newton_cycle``), then at it the event sequence,
the max |multiplier| by each method and each one's relative (Frobenius) distance to the
sensitivity Jacobian, and whether any perturbed simulation took another event sequence
(then the map is only piecewise smooth there and one-sided differences differ).
Simulations take no step cap (``ocp.simulate`` finds brief limit touches itself).

``python -m bench.gaits_floquet_agree [--point WALKER:KMH,M,DEG ...]`` writes
results/bench/gaits_floquet_agree.json and .md (points are merged into what is there, so
they can be run one at a time).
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
from problems.common.atomic import atomic_path
from problems.gaits.floquet_check import difference_sweep, power_iteration
from ocp.stride import held_limit_rows, stride
from problems.gaits.limit_cycles import _subspace, newton_cycle
from problems.gaits.step import step_problem
from problems.gaits.stored import read_table, stored_iterate, table_config

ROOT = Path(__file__).resolve().parents[1]
TABLES = {"anthropomorphic": ROOT / "results" / "gaits" / "anthropomorphic" / "table.csv",
          "kneed": ROOT / "results" / "gaits" / "kneed" / "table.csv"}
OUT = ROOT / "results" / "bench" / "gaits_floquet_agree"
POINTS = (("anthropomorphic", (5.0, 0.7, 0.0)), ("kneed", (5.0, 0.5, -2.15)), ("kneed", (5.0, 0.7, -2.15)))
"""A smooth cycle (the AW has no knees: heel strike its only event), a KW strike-release
gait, and the KW gait whose table multiplier (3.745) disagreed with differences
(1.596 / 1.414) and iteration (1.624) before the event-detection fix (its swing knee
touches its limit mid-swing)."""
STEPS = (1e-6, 1e-7)
JUMP_RATIO = 1e3
"""|S(x + h d) - S(x)| / h above which a perturbation counts as a jump of the map."""
POWER_SIZE = 1e-7
POWER_ITERATIONS = 20


def check(walker: str, point: tuple[float, float, float]) -> dict:
    TABLE = TABLES[walker]
    table = read_table(TABLE)
    k = next(k for k in range(len(table["status"]))
             if (float(table["speed_kmh"][k]), float(table["step_length_m"][k]), float(table["slope_deg"][k])) == point)
    request, w = stored_iterate(TABLE.with_suffix(".warm"), table, k, table_config(table, walker, k))
    model = request.build_model()
    values = step_layout(step_problem(request, model, request.intervals)).unpack(w)
    p, x_ocp = np.asarray(values["P"]).ravel(), np.asarray(values["X0"])[0]
    options = {"t_max": 3.0 * float(table["period_s"][k]) + 1.0}
    start = time.perf_counter()
    x, _, residual = newton_cycle(model, x_ocp, p, **options)
    sweep = difference_sweep(model, x, p, STEPS, **options)
    power = power_iteration(model, x, p, POWER_SIZE, POWER_ITERATIONS, **options)
    jumps = _jumps(model, x, p, STEPS[0], options)
    return {"walker": walker, "point": dict(zip(("speed_kmh", "step_length_m", "slope_deg"), point)),
            "knee_sequence": request.knee_sequence, "table_max_floquet": float(table["max_floquet"][k]),
            "newton_residual": residual, "events": sweep["events"],
            "sensitivity_max_multiplier": sweep["sensitivity_max_multiplier"], "sweep": sweep["sweep"],
            "power_growth": power["estimate"], "power_reason": power.get("reason"), "jumps": jumps,
            "wall_s": time.perf_counter() - start, "loadavg": os.getloadavg()}


def _jumps(model, x: np.ndarray, p: np.ndarray, h: float, options: dict) -> list[dict]:
    """Perturbations +-h along the held-limit subspace's basis whose next state moves by
    more than JUMP_RATIO h (the map jumps there), with their event times and the
    unperturbed ones: where the map is discontinuous, which event moved."""
    base = stride(model, x, p, **options)
    found = []
    for k, direction in enumerate(_subspace(held_limit_rows(model, x), len(x)).T):
        for sign in (1, -1):
            other = stride(model, x + sign * h * direction, p, **options)
            ratio = float(np.linalg.norm(other.x_plus - base.x_plus) / h)
            if ratio > JUMP_RATIO:
                found.append({"direction": f"{'+' if sign > 0 else '-'}{k}", "ratio": ratio,
                              "events": [(e.kind, e.time) for e in other.trajectory.events],
                              "unperturbed": [(e.kind, e.time) for e in base.trajectory.events]})
    return found


def markdown(rows: list[dict]) -> str:
    lines = ["# Floquet multipliers by two methods (issue 16 item 5)", "",
             "`python -m bench.gaits_floquet_agree` (see its docstring). Max |multiplier| at the exact cycle: "
             "sensitivity (variational equations + saltation), finite differences of the stride map "
             "(forward / backward / central, relative distance of the central Jacobian to the sensitivity one) "
             f"and the growth per step of a {POWER_SIZE:g} perturbation iterated {POWER_ITERATIONS} times.", "",
             "| walker | km/h | m | deg | events | table value (old code) | sensitivity | step | forward | backward | central "
             "| central vs sensitivity | other event sequence | iterated growth |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        pt = r["point"]
        for s in r["sweep"]:
            if "reason" in s:
                lines.append(f"| {r['walker']} | {pt['speed_kmh']:g} | {pt['step_length_m']:g} | {pt['slope_deg']:g} | | | | "
                             f"{s['step']:g} | {s['reason']} | | | | | |")
                continue
            lines.append(
                f"| {r['walker']} | {pt['speed_kmh']:g} | {pt['step_length_m']:g} | {pt['slope_deg']:g} "
                f"| {' '.join(r['events'])} "
                f"| {r['table_max_floquet']:.4g} | {r['sensitivity_max_multiplier']:.6g} | {s['step']:g} "
                f"| {s['forward_max_multiplier']:.6g} | {s['backward_max_multiplier']:.6g} "
                f"| {s['central_max_multiplier']:.6g} | {s['central_relative_distance']:.1e} "
                f"| {' '.join(s['other_event_sequence']) or '-'} | {r['power_growth']:.6g} |")
    lines += ["", "Verdicts (central differences at the smallest step within 1e-4 of the sensitivity Jacobian, "
              "relative, and the iterated growth within 1e-3 of its max |multiplier|: the methods AGREE):", ""]
    for r in rows:
        pt, last = r["point"], [s for s in r["sweep"] if "reason" not in s][-1]
        agree = last["central_relative_distance"] < 1e-4 and abs(r["power_growth"] / r["sensitivity_max_multiplier"]
                                                                  - 1) < 1e-3
        lines.append(f"* {r['walker']} {pt['speed_kmh']:g} km/h {pt['step_length_m']:g} m {pt['slope_deg']:g} deg: "
                     + ("AGREE" if agree else
                        f"DISAGREE: central differences {last['central_relative_distance']:.1e} from the sensitivity "
                        f"Jacobian, forward {last['forward_max_multiplier']:.4g} vs backward "
                        f"{last['backward_max_multiplier']:.4g}: the stride map is not smooth at this cycle"
                        + _jump_text(r.get("jumps", [])))
                     + f" (sensitivity {r['sensitivity_max_multiplier']:.6g}, iterated {r['power_growth']:.6g})")
    lines += ["", "Load average at each point's end: " + ", ".join(
        f"{r['walker']} {r['point']['speed_kmh']:g}/{r['point']['step_length_m']:g}/{r['point']['slope_deg']:g}: "
        f"{r['loadavg'][0]:.1f} ({r['wall_s']:.0f} s)" for r in rows) + "."]
    return "\n".join(lines) + "\n"


def _parse(text: str) -> tuple[str, tuple[float, float, float]]:
    walker, _, numbers = text.partition(":")
    problem = f"a point is WALKER:KMH,M,DEG with WALKER one of {sorted(TABLES)}, got {text!r}"
    try:
        values = tuple(float(v) for v in numbers.split(","))
    except ValueError:
        raise ValueError(problem) from None
    if walker not in TABLES or len(values) != 3:
        raise ValueError(problem)
    return walker, values


def _jump_text(jumps: list[dict]) -> str:
    if not jumps:
        return ""
    first = jumps[0]
    moved = [(a, b) for a, b in zip(first["unperturbed"], first["events"]) if abs(a[1] - b[1]) > 1e-4]
    where = "; ".join(f"{a[0]} at {a[1]:.4f} s moves to {b[1]:.4f} s" for a, b in moved[:2])
    return (f"; it jumps for {len(jumps)} of the {STEPS[0]:g} perturbations (|dS|/h up to "
            f"{max(j['ratio'] for j in jumps):.3g}): {where}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.gaits_floquet_agree", description=__doc__.split("\n\n")[0])
    parser.add_argument("--point", action="append", default=[],
                        help="a solved table point as WALKER:KMH,M,DEG, WALKER anthropomorphic or kneed (repeatable; "
                             "default: the three of POINTS)")
    args = parser.parse_args(argv)
    try:
        points = [_parse(text) for text in args.point] or list(POINTS)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = OUT.with_suffix(".json")
    rows = json.loads(path.read_text()) if path.exists() else []
    for walker, point in points:
        result = check(walker, point)
        rows = [r for r in rows if (r["walker"], tuple(r["point"].values())) != (walker, point)] + [result]
        print(f"{walker} {point}: sensitivity {result['sensitivity_max_multiplier']:.6g}, growth {result['power_growth']:.6g}",
              file=sys.stderr)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(rows, indent=1, default=float))
    with atomic_path(OUT.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
