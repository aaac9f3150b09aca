"""Which Floquet multipliers are right where two methods disagree: a step sweep of finite
differences of the exact stride map against the integrator's sensitivities.

The stability survey (central differences, relative step 1e-6, at the Newton cycle) and
the table's ``max_floquet`` (variational equations with saltation matrices at the
transcription's x0) disagreed on 2 of 5 Kneed Walker cycles (5 km/h, 0.7 m at -2.15 and
0 deg). For a smooth stride map S, one-sided differences (S(x + h d) - S(x)) / h converge
to the Jacobian at order 1 in h from both sides and central ones at order 2, until
rounding and the integrator's tolerance take over at small h; where S is only piecewise
smooth at x (a perturbation changes the order or number of the knee-limit events), the
forward and backward differences settle at *different* limits and the central difference
is their average, the Jacobian of neither side. So per step h this prints the max
|multiplier| of the forward, backward and central difference Jacobians, their relative
distance to the sensitivity Jacobian taken at the same state, and whether any perturbed
step had another event sequence than the unperturbed one. And, needing no Jacobian at
all, the growth of a small perturbation under the stride map itself (``power_iteration``:
S(x* + d) - x* renormalised to a fixed size each step converges to the dominant mode,
its growth ratio per step to the largest |multiplier|): what a walker perturbed off
the cycle actually does.

``python -m problems.gaits.floquet_check --table results/gaits/kneed/table.csv --point 5,0.7,-2.15``
``python -m problems.gaits.floquet_check --table results/gaits/kneed/table.csv --survey-every 8``
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ocp.hybrid import step_layout
from ocp.stride import NoHeelStrike, floquet_multipliers, held_limit_rows, stride, stride_jacobian
from problems.common.atomic import atomic_path
from problems.common.cli import Parser, fail, output_problem
from problems.gaits.limit_cycles import _subspace, horizon, newton_cycle
from problems.gaits.step import step_problem

STEPS = (1e-3, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-7)
"""Relative difference steps of the sweep (the survey used 1e-6)."""
POWER_SIZES = (1e-4, 1e-6)
"""Perturbation sizes of the power iteration."""


def _events(s) -> tuple[str, ...]:
    return tuple(e.kind for e in s.trajectory.events)


def difference_sweep(model, x0: np.ndarray, p: np.ndarray, steps: Sequence[float] = STEPS, **options) -> dict:
    """The sweep at ``x0`` (see the module docstring): per step its max |multiplier| by
    forward, backward and central differences, their distance to the sensitivity
    Jacobian (Frobenius, relative) and the perturbed directions whose event sequence
    differs; ``options`` go to the simulations."""
    constraints = held_limit_rows(model, x0)
    basis = _subspace(constraints, len(x0))
    exact = stride_jacobian(model, x0, p, constraints=constraints, method="sensitivity", **options)
    base = stride(model, x0, p, **options)
    reference = _events(base)
    norm = np.linalg.norm(exact)
    rows = []
    for h in steps:
        plus, minus, changed = [], [], []
        try:
            pairs = [(stride(model, x0 + h * d, p, **options), stride(model, x0 - h * d, p, **options))
                     for d in basis.T]
        except NoHeelStrike as exc:              # a perturbation this large falls
            rows.append({"step": h, "reason": str(exc)})
            continue
        for k, (sp, sm) in enumerate(pairs):
            plus.append(sp.x_plus)
            minus.append(sm.x_plus)
            changed += [f"+{k}"] * (_events(sp) != reference) + [f"-{k}"] * (_events(sm) != reference)
        plus, minus = np.column_stack(plus), np.column_stack(minus)
        jacobians = {"forward": basis.T @ (plus - base.x_plus[:, None]) / h,
                     "backward": basis.T @ (base.x_plus[:, None] - minus) / h,
                     "central": basis.T @ (plus - minus) / (2 * h)}
        row = {"step": h, "other_event_sequence": changed}
        for name, jac in jacobians.items():
            row[f"{name}_max_multiplier"] = float(np.max(np.abs(floquet_multipliers(jac))))
            row[f"{name}_relative_distance"] = float(np.linalg.norm(jac - exact) / norm)
        rows.append(row)
    return {"events": list(reference), "sensitivity_max_multiplier": float(np.max(np.abs(floquet_multipliers(exact)))),
            "sensitivity_multipliers": [float(v) for v in np.abs(floquet_multipliers(exact))], "sweep": rows}


def power_iteration(model, x: np.ndarray, p: np.ndarray, size: float = 1e-5, iterations: int = 25,
                    seed: int = 0, **options) -> dict:
    """Largest |multiplier| from iterating the stride map near its fixed point ``x``: a
    random perturbation of 2-norm ``size`` within the held-limit subspace, then
    ``iterations`` times d <- S(x + d) - S(x) (S(x) ~ x at the cycle; subtracting it
    cancels the residual), the growth ratio |S(x + d) - S(x)| / |d| recorded and d
    rescaled to ``size``. Returns the ratios, and their geometric mean over the last 10
    as the estimate (a complex pair makes the ratio oscillate around its modulus)."""
    basis = _subspace(held_limit_rows(model, x), len(x))
    unperturbed = stride(model, x, p, **options)
    base = unperturbed.x_plus
    d = basis @ np.random.default_rng(seed).standard_normal(basis.shape[1])
    d *= size / np.linalg.norm(d)
    ratios, before, images = [], None, [d / size]
    for _ in range(iterations):
        try:
            perturbed = stride(model, x + d, p, **options)
        except NoHeelStrike as exc:
            return {"size": size, "ratios": ratios, "estimate": math.nan, "reason": str(exc)}
        image = perturbed.x_plus - base
        before = (perturbed.x_minus - unperturbed.x_minus) / np.linalg.norm(d)
        ratios.append(float(np.linalg.norm(image) / np.linalg.norm(d)))
        images.append(image / np.linalg.norm(d))
        d = image * (size / np.linalg.norm(image))
    return {"size": size, "ratios": ratios, "estimate": _dominant_modulus(images, ratios),
            "geometric_mean": float(np.exp(np.mean(np.log(ratios[-10:])))),
            "direction": (d / size).tolist(), "pre_impact_direction": before.tolist()}


def _dominant_modulus(images: list[np.ndarray], ratios: list[float], window: int = 8) -> float:
    """Largest |root| of z^2 = a z + b fitted (least squares) to u_(k+2) = a u_(k+1) + b u_k
    over the last ``window`` iterates u_k of the unnormalised sequence u_(k+1) = J u_k
    (rebuilt from the normalised ones and their growth ratios): exact for a dominant real
    multiplier or complex pair, where the norm ratio alone oscillates (Garcia's pair
    -0.19 +- 0.56i, |0.589|: ratios 0.04-13)."""
    m = min(window, len(ratios))
    if m < 3:
        return float(ratios[-1]) if ratios else math.nan
    # u_j for the last m+1 vectors: images[-(m+1)] is unit, each next one scaled by the ratio
    scale = np.concatenate([[0.0], np.cumsum(np.log(ratios[-m:]))])
    units = [v / np.linalg.norm(v) for v in images[-(m + 1):]]
    u = [np.exp(s - scale[-1] / 2) * v for s, v in zip(scale, units)]
    lhs = np.column_stack([np.concatenate([u[j + 1] for j in range(m - 1)]),
                           np.concatenate([u[j] for j in range(m - 1)])])
    rhs = np.concatenate([u[j + 2] for j in range(m - 1)])
    (a, b), *_ = np.linalg.lstsq(lhs, rhs, rcond=None)
    return float(np.max(np.abs(np.roots([1.0, -a, -b]))))


def survey(csv_path: Path, every: int = 8, size: float = 1e-6, iterations: int = 25, start: int = 0,
           budget_s: float = math.inf) -> list[dict]:
    """Every ``every``-th solved row of a KW table from the ``start``-th: the growth per step of a perturbation
    of its transcription's x0 under the stride map (:func:`power_iteration`; x0 re-simulates
    within the table's 1e-4 gate, and subtracting S(x0) cancels the residual), the row's
    sensitivity value ``max_floquet`` (from the code that solved it), the sensitivity
    multipliers recomputed at x0 by the current code (``sensitivity_now``: after a fix of
    the saltation matrices), and the joint shares of the grown perturbation just before
    heel strike (``problems.gaits.stability.KNEED_JOINTS``). No row is started after
    ``budget_s`` seconds (the rows done are returned)."""
    from problems.gaits.stability import KNEED_JOINTS, KNEED_TO_JOINTS, Mode
    from problems.gaits.stored import read_table, stored_iterate, table_config

    table = read_table(csv_path)
    rows = []
    deadline = time.monotonic() + budget_s
    for k in [k for k in range(len(table["status"])) if table["status"][k] == "solved"][start::every]:
        if time.monotonic() > deadline:
            break
        found = stored_iterate(Path(csv_path).with_suffix(".warm"), table, k, table_config(table, "kneed", k))
        if found is None:
            continue
        request, w = found
        model = request.build_model()
        values = step_layout(step_problem(request, model, request.intervals)).unpack(w)
        p = np.asarray(values["P"]).ravel()
        row = {a: float(table[a][k]) for a in ("speed_kmh", "step_length_m", "slope_deg")}
        row.update(knee_sequence=request.knee_sequence, table_max_floquet=float(table["max_floquet"][k]))
        x0, options = np.asarray(values["X0"])[0], horizon(float(table["period_s"][k]))
        try:
            row["sensitivity_now"] = float(np.max(np.abs(floquet_multipliers(stride_jacobian(
                model, x0, p, constraints=held_limit_rows(model, x0), method="sensitivity", **options)))))
        except NoHeelStrike:
            row["sensitivity_now"] = math.nan
        run = power_iteration(model, x0, p, size, iterations, **options)
        row["growth"] = run["estimate"]
        if "pre_impact_direction" in run:
            shares = Mode(1.0, np.asarray(run["pre_impact_direction"])).joint_shares(KNEED_TO_JOINTS)
            row["pre_impact_joint_shares"] = dict(zip(KNEED_JOINTS, shares.round(4).tolist()))
        else:
            row["reason"] = run["reason"]
        rows.append(row)
        print(survey_line(row), flush=True)
    return rows


def survey_line(row: dict) -> str:
    where = f"{row['slope_deg']:+.2f} deg {row['speed_kmh']:g} km/h {row['step_length_m']:g} m {row['knee_sequence']}"
    now = f", sensitivity now {row['sensitivity_now']:.4g}" if "sensitivity_now" in row else ""
    if "reason" in row:
        return f"{where}: {row['reason']} (table max_floquet {row['table_max_floquet']:.4g}{now})"
    top = sorted(row["pre_impact_joint_shares"].items(), key=lambda kv: -kv[1])[:2]
    return (f"{where}: growth per step {row['growth']:.4g} (table max_floquet {row['table_max_floquet']:.4g}{now}); "
            "before heel strike " + ", ".join(f"{n} {100 * v:.0f} %" for n, v in top))


def survey_summary(rows: list[dict]) -> list[str]:
    """Counts: stable by growth vs by the table's sensitivity value; the stance knee's
    share of the grown perturbation of the unstable gaits."""
    from problems.gaits.stability import KNEED_JOINTS

    ok = [r for r in rows if "reason" not in r]
    unstable = [r for r in ok if r["growth"] >= 1.0]
    agree = sum((r["growth"] < 1.0) == (r["table_max_floquet"] < 1.0) for r in ok)
    lines = [f"{len(ok)} of {len(rows)} surveyed gaits iterated ({len(rows) - len(ok)} fell from a perturbation); "
             f"stable by growth {len(ok) - len(unstable)}, by the table's sensitivity value "
             f"{sum(r['table_max_floquet'] < 1.0 for r in ok)}; verdicts agree on {agree} of {len(ok)}; "
             f"|growth / max_floquet - 1| median {np.median([abs(r['growth'] / r['table_max_floquet'] - 1) for r in ok]):.2g}"
             if ok else "no gait iterated"]
    now = [r for r in ok if math.isfinite(r.get("sensitivity_now", math.nan))]
    if now:
        lines.append(f"sensitivity recomputed by the current code ({len(now)} of {len(ok)}): stable "
                     f"{sum(r['sensitivity_now'] < 1.0 for r in now)}; verdict as by growth on "
                     f"{sum((r['growth'] < 1.0) == (r['sensitivity_now'] < 1.0) for r in now)}; "
                     f"|growth / sensitivity now - 1| median "
                     f"{np.median([abs(r['growth'] / r['sensitivity_now'] - 1) for r in now]):.2g}, "
                     f"within 5 % on {sum(abs(r['growth'] / r['sensitivity_now'] - 1) <= 0.05 for r in now)}")
    if unstable:
        knee = [r["pre_impact_joint_shares"][KNEED_JOINTS[2]] for r in unstable]
        torso = [r["pre_impact_joint_shares"][KNEED_JOINTS[0]] for r in unstable]
        largest = sum(max(r["pre_impact_joint_shares"], key=r["pre_impact_joint_shares"].get) == KNEED_JOINTS[2]
                      for r in unstable)
        lines.append(f"unstable ({len(unstable)}): grown perturbation before heel strike: stance knee median "
                     f"{100 * np.median(knee):.0f} % (range {100 * min(knee):.0f}-{100 * max(knee):.0f} %), the largest "
                     f"share in {largest}; torso median {100 * np.median(torso):.0f} %")
    return lines


def table_cycle(csv_path: Path, point: dict):
    """(model, controls p, the transcription's x0, the Newton cycle x, its residual,
    simulation options, the row's ``max_floquet``) of a solved table point."""
    from problems.gaits.stored import read_table, stored_iterate, table_config

    table = read_table(csv_path)
    match = [k for k in range(len(table["status"])) if all(abs(float(table[a][k]) - v) < 1e-9 for a, v in point.items())]
    if not match or table["status"][match[0]] != "solved":
        raise ValueError(f"{csv_path} has no solved point {point}")
    k = match[0]
    request, w = stored_iterate(Path(csv_path).with_suffix(".warm"), table, k, table_config(table, "kneed", k))
    model = request.build_model()
    values = step_layout(step_problem(request, model, request.intervals)).unpack(w)
    p = np.asarray(values["P"]).ravel()
    x_ocp = np.asarray(values["X0"])[0]
    options = horizon(float(table["period_s"][k]))
    x, _, residual = newton_cycle(model, x_ocp, p, **options)
    return model, p, x_ocp, x, residual, options, float(table["max_floquet"][k])


def check_point(csv_path: Path, point: dict, steps: Sequence[float] = STEPS) -> dict:
    """The sweep at the Newton cycle of a table point, and the sensitivity multipliers at
    the transcription's x0 (where the table's ``max_floquet`` comes from)."""
    model, p, x_ocp, x, residual, options, table_value = table_cycle(csv_path, point)
    try:
        at_ocp = float(np.max(np.abs(floquet_multipliers(stride_jacobian(
            model, x_ocp, p, constraints=held_limit_rows(model, x_ocp), method="sensitivity", **options)))))
    except NoHeelStrike:                          # the transcription's x0 itself falls
        at_ocp = math.nan
    result = {"point": point, "newton_residual": residual, "table_max_floquet": table_value,
              "sensitivity_max_multiplier_at_transcription_x0": at_ocp,
              "distance_newton_to_transcription_x0": float(np.max(np.abs(x - x_ocp)))}
    result.update(difference_sweep(model, x, p, steps, **options))
    result["power_iteration"] = [power_iteration(model, x, p, size, **options) for size in POWER_SIZES]
    return result


def report_lines(result: dict) -> list[str]:
    pt = result["point"]
    lines = [f"{pt['speed_kmh']:g} km/h, {pt['step_length_m']:g} m, {pt['slope_deg']:g} deg: table max_floquet "
             f"{result['table_max_floquet']:.4g}; sensitivity at the transcription's x0 "
             f"{result['sensitivity_max_multiplier_at_transcription_x0']:.4g}, at the Newton cycle "
             f"{result['sensitivity_max_multiplier']:.4g} (residual {result['newton_residual']:.1e}, "
             f"{result['distance_newton_to_transcription_x0']:.1e} from x0); events {' '.join(result['events'])}",
             "  step      forward   backward  central   | rel. distance to sensitivity f / b / c | other events"]
    for r in result["sweep"]:
        if "reason" in r:
            lines.append(f"  {r['step']:.0e}  {r['reason']}")
            continue
        lines.append(f"  {r['step']:.0e}  {r['forward_max_multiplier']:8.4g}  {r['backward_max_multiplier']:8.4g}  "
                     f"{r['central_max_multiplier']:8.4g}  | {r['forward_relative_distance']:.1e} / "
                     f"{r['backward_relative_distance']:.1e} / {r['central_relative_distance']:.1e} | "
                     f"{' '.join(r['other_event_sequence']) or '-'}")
    for run in result.get("power_iteration", []):
        if "reason" in run:
            lines.append(f"  stride map iterated from a perturbation of {run['size']:.0e}: {run['reason']} after "
                         f"{len(run['ratios'])} steps (ratios " + ", ".join(f"{v:.3g}" for v in run["ratios"]) + ")")
            continue
        lines.append(f"  stride map iterated from a perturbation of {run['size']:.0e}: growth per step "
                     f"{run['estimate']:.4g} (last ratios " + ", ".join(f"{v:.3g}" for v in run["ratios"][-5:]) + ")")
    return lines


def _point(text: str) -> dict:
    parts = text.split(",")
    if len(parts) != 3:
        raise ValueError(f"a point is KMH,M,DEG, got {text!r}")
    return dict(zip(("speed_kmh", "step_length_m", "slope_deg"), (float(v) for v in parts)))


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.gaits.floquet_check", description=__doc__.split("\n\n")[0])
    parser.add_argument("--table", type=Path, required=True, help="Kneed Walker table.csv with its table.warm/")
    parser.add_argument("--point", action="append", default=[],
                        help="a solved point as SPEED_KMH,STEP_M,SLOPE_DEG (repeatable): the step sweep there")
    parser.add_argument("--survey-every", type=int,
                        help="survey every N-th solved row by iterating the stride map (growth per step, which "
                             "joint the grown perturbation is in)")
    parser.add_argument("--survey-start", type=int, default=0, help="first solved row of the survey (default 0)")
    parser.add_argument("--survey-budget-s", type=float, default=math.inf,
                        help="start no survey row after this many seconds (default: no limit)")
    parser.add_argument("--json", type=Path, help="also write the results to this JSON file (atomically)")
    args = parser.parse_args(argv)
    if not args.table.is_file():
        fail(f"no such file: {args.table}")
    if args.json and (problem := output_problem(args.json)):
        fail(problem)
    try:
        points = [_point(t) for t in args.point]
    except ValueError as exc:
        fail(str(exc))
    if not points and args.survey_every is None:
        fail("give --point and/or --survey-every")
    if args.survey_every is not None and args.survey_every < 1:
        fail(f"--survey-every must be >= 1, got {args.survey_every}")
    results = []
    for point in points:
        try:
            results.append(check_point(args.table, point))
        except (ValueError, NoHeelStrike, RuntimeError) as exc:
            fail(f"{point}: {exc}")
        print("\n".join(report_lines(results[-1])), flush=True)
    if args.survey_every is not None:
        rows = survey(args.table, args.survey_every, start=args.survey_start, budget_s=args.survey_budget_s)
        print("\n".join(survey_summary(rows)), flush=True)
        results.append({"table": str(args.table), "every": args.survey_every, "start": args.survey_start,
                        "survey": rows})
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
