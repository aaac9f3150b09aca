"""How close the committed Kneed Walker table's solved gaits are to a scuff (issue 16 items 2
and 5): the swing foot's clearance as the legs pass, and what a tiny perturbation of the
gait's first state does to the exact step.

Per sampled solved row (its stored optimum re-simulated and judged, no solve:
``problems.gaits.stored.stored_gait``):

* clearance as the legs pass: the least swing-foot height above the ground (guard value,
  m) where the swing foot is within ``PASS_M`` of the stance foot (along the slope), at the
  transcription's collocation points and along the exact re-simulated step;
* perturbations: the exact step from the gait's first state moved by +-``EPS`` along each
  direction of the state space that keeps the held knee limits (``ocp.stride.held_limit_rows``),
  2 n strides; counted: those whose step ends differently (period changes by > 1 ms), and
  among them the scuffs (a heel strike with a step under 5 cm: the swing foot touching the
  ground as the legs pass);
* when the swing knee strikes its limit and when the legs pass on the exact step, and the
  knee angles then (both straight: the swing foot is where the stance foot is, on the ground);
* the max |Floquet multiplier| of the judge (integrator sensitivities: the derivative of the
  smooth branch of the stride map) beside.

``python -m bench.gaits_scuff [--per-slope 3]`` writes results/bench/gaits_scuff.json and .md.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from ocp.stride import NoHeelStrike, held_limit_rows, stride
from problems.common.atomic import atomic_path
from problems.gaits.stored import read_table, stored_gait, table_config

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "results" / "gaits" / "kneed" / "table.csv"
PASS_M = 0.01
"""Half-width (m) of the band around the legs' passing where the clearance is read."""
EPS = 1e-6
"""Size of a perturbation of the first state (rad, rad/s)."""
SCUFF_STEP_M = 0.05
BENDS_RAD = np.array([0.05, 0.1, 0.2, 0.3, 0.4])
"""Swing-knee bends (rad) tried at the passing state (the eccentric foot: a small bend lowers it)."""


def clearance(model, states: np.ndarray) -> float:
    """Least guard value (m) where the swing foot is within ``PASS_M`` of the stance foot
    (NaN if the step never passes there)."""
    value, ahead = model.heel_strike.map(states.shape[0])(states.T)
    value, ahead = np.asarray(value).ravel(), np.asarray(ahead).ravel()
    near = np.abs(ahead) <= PASS_M
    return float(value[near].min()) if near.any() else float("nan")


def passing(model, trajectory) -> dict:
    """When the legs pass on the exact step (s; the swing foot nearest the stance foot along
    the slope), the knee angles then (deg, 0 = straight), how far the hip is ahead of the
    stance foot's centre then (m, along the slope: 0 = mid-stance; with both legs straight
    the swing foot clears the ground on both sides of the passing only there), the swing
    foot's clearance (mm) there with the swing knee bent by ``BENDS_RAD`` instead, and when
    the swing knee first strikes its limit (s; NaN if it does not)."""
    states, times = np.asarray(trajectory.states), np.asarray(trajectory.times)
    _, ahead = model.heel_strike.map(states.shape[0])(states.T)
    i = int(np.argmin(np.abs(np.asarray(ahead).ravel())))
    strikes = [e.time for e in trajectory.events if getattr(e, "kind", "") == "limit:swing_knee"]
    points = np.asarray(model.points(states[i]))
    hip, foot = (points[0, model.point_names.index(n)] for n in ("hip", "stance_foot"))
    bent = np.repeat(states[i][None, :], len(BENDS_RAD), axis=0)
    bent[:, 4] -= BENDS_RAD                                   # swing shank rotated back: knee bent
    lifted = np.asarray(model.heel_strike.map(len(BENDS_RAD))(bent.T)[0]).ravel()
    return dict(passing_s=float(times[i]), swing_knee_deg=float(np.degrees(states[i, 3] - states[i, 4])),
                hip_ahead_m=float(hip - foot), clearance_bent_mm=[float(1e3 * v) for v in lifted],
                stance_knee_deg=float(np.degrees(states[i, 1] - states[i, 2])),
                swing_knee_strike_s=float(strikes[0]) if strikes else float("nan"))


def perturbations(model, x0: np.ndarray, p: np.ndarray, period: float) -> dict:
    """The exact step from ``x0`` moved by +-``EPS`` along each direction keeping the held
    limits: how many end differently, how many of those are scuffs."""
    rows = held_limit_rows(model, x0)
    if len(rows):
        _, sv, vt = np.linalg.svd(np.atleast_2d(rows))
        basis = vt[int(np.sum(sv > 1e-12 * sv.max())):].T
    else:
        basis = np.eye(len(x0))
    base = stride(model, x0, p, t_max=3 * period + 1.0).period
    changed = scuffs = 0
    for direction in basis.T:
        for sign in (1.0, -1.0):
            try:
                step = stride(model, x0 + sign * EPS * direction, p, t_max=3 * period + 1.0)
            except (NoHeelStrike, RuntimeError):
                changed += 1
                continue
            if abs(step.period - base) > 1e-3:
                changed += 1
                scuffs += step.step_length < SCUFF_STEP_M
    return dict(strides=2 * basis.shape[1], changed=changed, scuffs=scuffs)


def run(per_slope: int, slopes: list[float] | None = None) -> list[dict]:
    table = read_table(TABLE)
    config = table_config(table, "kneed")
    rows = []
    for slope in slopes or sorted(set(float(s) for s in table["slope_deg"])):
        solved = [k for k in range(len(table["status"]))
                  if table["status"][k] == "solved" and float(table["slope_deg"][k]) == slope
                  and str(table["point_method"][k] if "point_method" in table else "") in ("", "nan")]
        solved.sort(key=lambda k: (table["speed_kmh"][k], table["step_length_m"][k]))
        for k in solved[::max(1, len(solved) // per_slope)][:per_slope]:
            t0 = time.perf_counter()
            gait = stored_gait(TABLE.with_suffix(".warm"), table, k, config)
            if gait is None or gait.status != "solved":
                continue
            model = gait.request.build_model()
            p = np.array([gait.controls[c] for c in model.control_names])
            row = dict(point=[float(table[a][k]) for a in ("speed_kmh", "step_length_m", "slope_deg")],
                       knee_sequence=gait.request.knee_sequence,
                       clearance_nodes_m=clearance(model, gait.states),
                       clearance_exact_m=clearance(model, np.asarray(gait.resim.trajectory.states)),
                       max_floquet=float(np.max(np.abs(gait.floquet))), **passing(model, gait.resim.trajectory),
                       **perturbations(model, gait.x0, p, gait.period), wall_s=0.0)
            row["wall_s"] = time.perf_counter() - t0
            rows.append(row)
            print(f"{row['point']}: clearance {row['clearance_nodes_m']:.2e} m, {row['changed']}/{row['strides']} "
                  f"perturbed steps end differently ({row['scuffs']} scuffs)", file=sys.stderr)
    return rows


def markdown(rows: list[dict], loads: list[float]) -> str:
    lines = ["# Solved KW table gaits next to a scuff", "",
             "`python -m bench.gaits_scuff` (see its docstring; table `results/gaits/kneed/table.csv`, its own rows "
             f"only, not the stages' relabelled ones; load averages {', '.join(f'{x:.1f}' for x in loads)}). Clearance: least swing-foot "
             f"height above the ground within {PASS_M * 100:g} cm of the stance foot (m). Perturbed: of the 2 n "
             f"exact steps from the first state moved by +-{EPS:g} along each direction keeping the held limits, "
             "those whose step ends differently (period change > 1 ms), and the scuffs among them (step < 5 cm).", "",
             "| km/h | m | deg | sequence | clearance at collocation points (m) | clearance, exact step (m) | "
             "swing knee strikes (s) | legs pass (s) | knees then, swing / stance (deg) | hip ahead of stance foot then (mm) | "
             "perturbed steps ending differently | scuffs | max |Floquet| (sensitivity) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v, m, d = r["point"]
        lines.append(f"| {v:g} | {m:g} | {d:g} | {r['knee_sequence']} | {r['clearance_nodes_m']:.2e} | "
                     f"{r['clearance_exact_m']:.2e} | {r.get('swing_knee_strike_s', float('nan')):.4f} | "
                     f"{r.get('passing_s', float('nan')):.4f} | {r.get('swing_knee_deg', float('nan')):.2f} / "
                     f"{r.get('stance_knee_deg', float('nan')):.2f} | {1e3 * r.get('hip_ahead_m', float('nan')):.1f} | "
                     f"{r['changed']} of {r['strides']} | {r['scuffs']} | "
                     f"{r['max_floquet']:.3g} |")
    fragile = sum(r["changed"] > 0 for r in rows)
    early = sum(r.get("swing_knee_strike_s", float("nan")) < r.get("passing_s", float("nan")) for r in rows)
    lines += ["", f"In {early} of {len(rows)} the swing knee strikes its limit (locks straight) before the legs pass."]
    bent = np.array([r["clearance_bent_mm"] for r in rows if "clearance_bent_mm" in r])
    if bent.size:
        lines += ["", "Swing-foot clearance (mm) at the passing state with the swing knee bent instead (median [min, max] "
                  "over the rows): " + "; ".join(f"{b:g} rad {np.median(c):.2f} [{c.min():.2f}, {c.max():.2f}]"
                                                 for b, c in zip(BENDS_RAD, bent.T))
                  + ". A small bend lowers the eccentric foot into the ground."]
    hips = [1e3 * r["hip_ahead_m"] for r in rows if "hip_ahead_m" in r]
    if hips:
        lines += ["", f"As the legs pass, the hip is {min(hips):.1f} to {max(hips):.1f} mm ahead of the stance foot's "
                  f"centre ({len(hips)} rows; median |.| {np.median(np.abs(hips)):.1f} mm): the straight-legged passing "
                  "is a tangency of the clearance at mid-stance."]
    lines += ["", f"{fragile} of {len(rows)} sampled solved gaits change their step under a {EPS:g} perturbation "
              f"of the first state; {sum(r['scuffs'] > 0 for r in rows)} of them scuff.", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_scuff", description=__doc__.split("\n\n")[0])
    p.add_argument("--per-slope", type=int, default=3, help="solved rows sampled per slope (default 3)")
    p.add_argument("--slope", type=float, action="append",
                   help="only this slope (deg; repeatable): its rows replace that slope's in an existing --out")
    p.add_argument("--out", type=Path, default=ROOT / "results" / "bench" / "gaits_scuff.json")
    args = p.parse_args(argv)
    if args.per_slope < 1:
        print("error: --per-slope must be at least 1", file=sys.stderr)
        return 2
    load = os.getloadavg()
    old = json.loads(args.out.read_text()) if args.slope and args.out.exists() else dict(commands=[], rows=[])
    rows = [r for r in old["rows"] if r["point"][2] not in (args.slope or [])] + run(args.per_slope, args.slope)
    rows.sort(key=lambda r: (r["point"][2], r["point"][0], r["point"][1]))
    commands = old["commands"] + [dict(command=" ".join(["python -m bench.gaits_scuff", *sys.argv[1:]]),
                                       loadavg=load)]
    with atomic_path(args.out) as tmp:
        tmp.write_text(json.dumps(dict(commands=commands, rows=rows), indent=1) + "\n")
    with atomic_path(args.out.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(rows, [c["loadavg"][0] for c in commands]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
