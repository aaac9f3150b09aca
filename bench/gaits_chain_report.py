"""The report of ``bench.gaits_chain``: the JSON it keeps, its markdown, and the exact gaits
its chains found at rows the committed Kneed Walker table has failed, as the table's ladder
stage takes them up (``python -m problems.gaits.table_ladder DIR --points P --sources S``).

``python -m bench.gaits_chain_report [--chains results/bench/gaits_chain.json] [--table
results/gaits/kneed/table.csv]`` rewrites the markdown beside the JSON and prints one line per
failed row a passive chain solved (intervals, transcription error: the re-simulation of the
transcription's own first state, max |x(T+) - x0|), then the ``--points`` and ``--sources``
strings. Energies are J/kg per step (the model's mass is 1 kg; positive: put in)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from problems.common.atomic import atomic_path
from problems.gaits.stored import read_table

ROOT = Path(__file__).resolve().parents[1]


def read_report(path: Path) -> dict:
    """The stored report (``{"parts": {}}`` when there is none yet)."""
    return json.loads(path.read_text(encoding="utf-8")) if path.exists() else {"parts": {}}


def exact_passive(row: dict, intervals: int | None) -> dict | None:
    """(intervals, transcription error, cost) of a passive grid step that is an exact gait
    (judged solved, or solved by its refinement), else None."""
    judged, refined = row.get("judge") or {}, row.get("refined") or {}
    if judged.get("status") == "solved":
        return dict(intervals=intervals, transcription_error=judged["transcription_error"], cost=row["cost"])
    if refined.get("status") == "solved":
        return dict(intervals=refined["intervals"], transcription_error=refined["transcription_error"],
                    cost=refined["cost"])
    return None


def _key(point: Sequence[float]) -> tuple[float, float, float]:
    return float(point[0]), float(point[1]), float(point[2])


def exact_at_failed(report: dict, table: Mapping[str, np.ndarray]) -> dict[tuple[float, float, float], list[dict]]:
    """Failed table point -> the passive chains' exact gaits there (chain, seed, intervals,
    transcription error, cost); relaxed chains' gaits are of another model (not taken up)."""
    status = {(float(table["speed_kmh"][k]), float(table["step_length_m"][k]), float(table["slope_deg"][k])):
              str(table["status"][k]) for k in range(len(table["status"]))}
    found: dict[tuple[float, float, float], list[dict]] = {}
    for key, part in report["parts"].items():
        if part.get("relaxed"):
            continue
        for row in part["steps"]:
            gait = exact_passive(row, part.get("intervals")) if row.get("grid") and not row.get("seed") else None
            if gait and status.get(_key(row["point"])) == "failed":
                found.setdefault(_key(row["point"]), []).append(dict(gait, chain=key, seed=_key(part["seed"])))
    return dict(sorted(found.items()))


def _g(value, spec: str = ".3g") -> str:
    return "-" if value is None else format(value, spec)


def _point(p: Sequence[float]) -> str:
    """A point as table_ladder's --points entry: 'km/h,m,deg'."""
    return ",".join(f"{float(v):g}" for v in p)


def tightened(t: dict) -> str:
    """One ``bench.gaits_chain.tighten`` step: the raised lower bounds and what they gave."""
    bounds = ", ".join(f"{n} >= {lo:.3g}" for n, (lo, _) in t["bounds"].items())
    j = t.get("judge")
    if j is None:
        return f"bounds {bounds}: {t['ipopt_status']}"
    text = f"bounds {bounds}: {j['status']}, transcription {_g(j['transcription_error'], '.2g')}"
    if j.get("exact"):
        w = j["exact"]["totals"]
        text += (f", dK1 {j['controls']['dK1']:.4g}, dTo {j['controls']['dTo']:.4g}, dampers "
                 f"{w['stance_knee_damper']:+.4f} / {w['torso_damper']:+.4f} J/kg")
    return text


def verdict(row: dict, relaxed: bool) -> str:
    """A grid step's verdict in a few words (and its exact orbit's damper works when relaxed)."""
    j = row.get("judge")
    if j is None:
        return "not converged" if not row["success"] else "-"
    text = f"{j['status']}, transcription {_g(j['transcription_error'], '.2g')}"
    if relaxed:
        c = j["controls"]
        text += f" on {j['intervals']} intervals, dK1 {c['dK1']:.4g}, dTo {c['dTo']:.4g}, max mult. {_g(j['max_floquet'])}"
        if j.get("exact"):
            t = j["exact"]["totals"]
            text += (f"; exact orbit: stance-knee damper {t['stance_knee_damper']:+.4f}, torso damper "
                     f"{t['torso_damper']:+.4f}, swing-knee damper {t['swing_knee_damper']:+.4f} J/kg per step, "
                     f"collision {j['exact']['collision']:+.4f}, climb {j['exact']['climb']:+.4f}")
        elif j["status"] != "solved":
            text += f" ({j['reason'][:80]})"
        return text + "".join(f"; {tightened(t)}" for t in row.get("tighten", []))
    f = row.get("refined")
    if f:
        text += (f"; refined on {f['intervals']} intervals{' (%d deeper)' % f['deeper'] if f.get('deeper') else ''}: "
                 f"{f['status']}, transcription {_g(f['transcription_error'], '.2g')}, cost {f['cost']:.4g}")
    return text


def raised_end(tighten: list[dict]) -> str:
    """Where a bound-raising path ends: its last exact gait's bounds and damper works, and the raise after it."""
    exact = [t for t in tighten if (t.get("judge") or {}).get("exact")]
    last = exact[-1] if exact else None
    after = next((t for t in tighten if last is None or t["fraction"] < last["fraction"]), None)
    text = "none exact" if last is None else (
        f"exact down to dTo >= {last['bounds']['dTo'][0] + 0.0:.3g}, dK1 >= {last['bounds']['dK1'][0] + 0.0:.3g} (torso damper "
        f"{last['judge']['exact']['totals']['torso_damper']:+.3f}, stance knee "
        f"{last['judge']['exact']['totals']['stance_knee_damper']:+.3f} J/kg)")
    if after is not None:
        got = (after.get("judge") or {}).get("status") or after["ipopt_status"]
        text += f"; dTo >= {after['bounds']['dTo'][0] + 0.0:.3g}: {got}"
    return text


def relaxed_summary(report: dict, table: Mapping[str, np.ndarray] | None) -> list[str]:
    """One line per grid point of the relaxed chains: the table's status there, the relaxed
    verdict, the dampers and their works on the exact orbit, and where the bound-raising
    path ends (``bench.gaits_chain.tighten``)."""
    status = {} if table is None else {
        (float(table["speed_kmh"][k]), float(table["step_length_m"][k]), float(table["slope_deg"][k])):
        str(table["status"][k]) for k in range(len(table["status"]))}
    lines = ["| km/h, m, deg | table | relaxed chain | verdict with dK1, dTo relaxed | dK1, dTo | exact orbit: stance-knee, "
             "torso, swing-knee damper J/kg per step | raising the lower bounds towards 0 |", "|---|---|---|---|---|---|---|"]
    for key, part in report["parts"].items():
        for r in part["steps"] if part.get("relaxed") else []:
            j = r.get("judge")
            if not r.get("grid") or j is None:
                continue
            t = (j.get("exact") or {}).get("totals")
            works = f"{t['stance_knee_damper']:+.3f}, {t['torso_damper']:+.3f}, {t['swing_knee_damper']:+.3f}" if t else "-"
            lines.append(f"| {_point(r['point'])} | {status.get(_key(r['point']), '-')} | {key} | {j['status']}, "
                         f"transcription {_g(j['transcription_error'], '.2g')} on {j['intervals']} | "
                         f"{j['controls']['dK1']:.3g}, {j['controls']['dTo']:.3g} | {works} | "
                         f"{raised_end(r['tighten']) if r.get('tighten') else '-'} |")
    return lines


def why_summary(why: Mapping | None) -> list[str]:
    """The one-line physical reason per row that does not walk relaxed (``bench.gaits_chain_why``'s
    JSON, its ``reason`` per row), or nothing."""
    if not why:
        return []
    return ["", "## Why the rows that do not walk relaxed fail (`python -m bench.gaits_chain_why`, "
                "results/bench/gaits_chain_why.md)", "", "| km/h, m, deg | reason |", "|---|---|",
            *[f"| {name} | {r['reason']} |" for name, r in why["rows"].items() if "reason" in r]]


def markdown(report: dict, table: Mapping[str, np.ndarray] | None = None, why: Mapping | None = None) -> str:
    """The report: the commands, the relaxed chains' grid points (``relaxed_summary``), why the rows
    that do not walk relaxed fail (``why_summary``), then per chain its steps."""
    lines = ["# Kneed Walker continuation chains through the table's unsolved rows", "",
             "`python -m bench.gaits_chain` (see its docstring; rungs of at most 0.25 km/h / 0.05 m, one halving, "
             "300 IPOPT iterations and 150 s per rung). Energies in J/kg per step (the model's mass is 1 kg; positive: "
             "put in). Controls on a bound: value (side, |bound multiplier|).", "",
             *[f"- `{c['command']}` (code {c['code']}, load {c['loadavg'][0]:.1f})" for c in report.get("commands", [])],
             "", "## The dampers' lower bounds relaxed (dK1 >= -10, dTo >= -50): every grid point", "",
             *relaxed_summary(report, table), *why_summary(why)]
    for key, part in report["parts"].items():
        bounds = ", ".join(f"{n} {lo:g}..{hi:g}" for n, (lo, hi) in part.get("bounds", {}).items())
        lines += ["", f"## {key}: {part['knee_sequence']} from {_point(part['seed'])}"
                  f"{' (relaxed: ' + bounds + ')' if part.get('relaxed') else ''}, {part.get('intervals', '-')} "
                  f"intervals, {'finished' if part['finished'] else 'unfinished'} (load {part['loadavg'][0]:.1f})", ""]
        if part.get("seed_error"):
            lines += [f"Not run: {part['seed_error']}."]
            continue
        lines += ["| km/h, m, deg | IPOPT, its, s | cost | controls on a bound | transcribed damper works "
                  "(stance knee, torso) | verdict at a grid point |", "|---|---|---|---|---|---|"]
        for r in part["steps"]:
            on = ", ".join(f"{n}={b['value']:.3g} ({b['bound']}, {b['multiplier']:.2g})"
                           for n, b in r["controls_at_bounds"].items())
            d = r.get("dampers")
            works = f"{d['stance_knee_damper']:+.4f}, {d['torso_damper']:+.4f}" if d else "-"
            lines.append(f"| {_point(r['point'])}{' (seed)' if r.get('seed') else ''} | {r['ipopt_status']}, "
                         f"{r['iterations']}, {r['wall_s']:.0f} | {r['cost']:.4g} | {on} | {works} | "
                         f"{verdict(r, part.get('relaxed', False)) if r.get('grid') else '-'} |")
    return "\n".join(lines) + "\n"


def write(path: Path, report: dict, table: Mapping[str, np.ndarray] | None = None) -> None:
    """The JSON (the numbers first) and the markdown beside it (with ``table``'s status per point), atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
    why = path.with_name("gaits_chain_why.json")
    with atomic_path(path.with_suffix(".md")) as tmp:
        tmp.write_text(markdown(report, table, json.loads(why.read_text()) if why.is_file() else None),
                       encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring); exit 2 when an input file is missing."""
    p = argparse.ArgumentParser(prog="python -m bench.gaits_chain_report", description=__doc__.split("\n\n")[0])
    p.add_argument("--chains", type=Path, default=ROOT / "results" / "bench" / "gaits_chain.json")
    p.add_argument("--table", type=Path, default=ROOT / "results" / "gaits" / "kneed" / "table.csv")
    args = p.parse_args(argv)
    for path in (args.chains, args.table):
        if not path.is_file():
            print(f"error: {path}: no such file", file=sys.stderr)
            return 2
    report, table = read_report(args.chains), read_table(args.table)
    write(args.chains, report, table)
    found = exact_at_failed(report, table)
    for point, gaits in found.items():
        print(f"{_point(point)}: " + "; ".join(
            f"chain '{g['chain']}' from {_point(g['seed'])}: {g['intervals']} intervals, transcription "
            f"{g['transcription_error']:.2g}, cost {g['cost']:.4g}" for g in gaits))
    print(f"{len(found)} failed rows of {args.table} ({int(sum(table['status'] == 'solved'))} solved of "
          f"{len(table['status'])}) have an exact gait in {args.chains}")
    print("--points '" + ";".join(_point(q) for q in found) + "'")
    print("--sources '" + ";".join(dict.fromkeys(_point(g["seed"]) for v in found.values() for g in v)) + "'")
    return 0


if __name__ == "__main__":
    sys.exit(main())
