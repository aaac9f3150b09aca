"""The per-case table and the targets table of results/README.md "Smoothing" from a corpus run
(no solve): ``python results/smooth/readme_table.py results/smooth/<run>``.

Per case (the run's order of ``summary.json`` ``clips``), from ``clips/<case>.json`` and
``summary.json`` ``smoother_stages``: the smoother's MPJPE, its start's (3 Hz fit), the best
baseline's (and which), the input's; acceleration error of smoother / start / Butterworth;
sole skate / penetration / float of the smoother and of the Butterworth filter (n/a on
pelvis-relative cases); ground angle and offset error, gravity angle, root force; GRF r and
stance peak error per foot (with plates); iterations per stage, the distinct stage statuses
and the row status; wall and CPU s. Then the counts of "What the table says" (:func:`counts`) and
the targets table of ``summary.json``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

BASELINES = ("butterworth", "moving_average", "gcv_spline")


def rows_of(run: Path, case: str) -> dict[str, dict]:
    """method -> row of the clip record ``case``."""
    return {r["method"]: r for r in json.loads((run / "clips" / f"{case}.json").read_text())["rows"]}


def f(value, digits: int) -> str:
    """A number with ``digits`` decimals, or '' when missing."""
    return "" if not isinstance(value, (int, float)) else f"{value:.{digits}f}"


def case_line(run: Path, case: str, stages: list[dict]) -> str:
    """One markdown row of the per-case table."""
    r = rows_of(run, case)
    s, st, bw = r["smoother"], r["start"], r["butterworth"]
    best = min(BASELINES, key=lambda m: r[m]["mpjpe_mm"])
    rel = case.endswith("-relative")
    feet = lambda row: f"{f(row.get('skate_sole_mm'), 1)} / {f(row.get('penetration_sole_mm'), 2)} / {f(row.get('float_sole_mm'), 1)}"  # noqa: E731
    grf = (f"{f(s['grf_corr_left'], 2)} / {f(s['grf_corr_right'], 2)}, {f(s['grf_peak_err_left_pct'], 0)} / "
           f"{f(s['grf_peak_err_right_pct'], 0)}" if "grf_corr_left" in s else "")
    statuses = list(dict.fromkeys(x["status"] for x in stages))
    its = "+".join(str(x["iterations"]) for x in stages)
    return (f"| {case} | {f(s['mpjpe_mm'], 1)} | {f(st['mpjpe_mm'], 1)} | {f(r[best]['mpjpe_mm'], 1)} ({best}) | "
            f"{f(r['input']['mpjpe_mm'], 1)} | {f(s['accel_mm'], 2)} / {f(st['accel_mm'], 2)} / {f(bw['accel_mm'], 2)} | "
            f"{feet(s)} | {'n/a' if rel else feet(bw)} | {f(s['ground_angle_deg'], 2)} / {f(s['ground_offset_mm'], 1)} | "
            f"{f(s['gravity_angle_deg'], 2)} | {f(s['root_force_pct'], 2)} | {grf} | {its} {', '.join(statuses)} "
            f"({s['status']}) | {f(s['time_s'], 0)} | {f(s['cpu_s'], 0)} |")


def counts(run: Path, cases: list[str]) -> str:
    """The smoother rows' statuses, how many cases the smoother beats its start on (MPJPE,
    acceleration), the start's MPJPE against the best baseline, the cases whose best baseline is
    above the raw input, and the ranges of MPJPE and acceleration error."""
    rows = {c: rows_of(run, c) for c in cases}
    sm = {c: r["smoother"] for c, r in rows.items() if "smoother" in r}
    best = {c: min(r[m]["mpjpe_mm"] for m in BASELINES) for c, r in rows.items()}
    worse = [c for c in cases if best[c] > rows[c]["input"]["mpjpe_mm"]]
    statuses = {}
    for c in sm:
        statuses[sm[c]["status"]] = statuses.get(sm[c]["status"], 0) + 1
    rng = lambda key, method: (min(rows[c][method][key] for c in sm), max(rows[c][method][key] for c in sm))  # noqa: E731
    n = len(cases)
    return (f"Smoother rows: {len(sm)} of {n} cases, " + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
            + f". MPJPE below its own start on {sum(sm[c]['mpjpe_mm'] < rows[c]['start']['mpjpe_mm'] for c in sm)} of {n} "
            f"cases, acceleration error below its start's on {sum(sm[c]['accel_mm'] < rows[c]['start']['accel_mm'] for c in sm)} "
            f"of {n}; the start is below the best baseline on {sum(rows[c]['start']['mpjpe_mm'] < best[c] for c in cases)} of {n}. "
            f"Best baseline's MPJPE above the raw input's on {len(worse)} of {n} cases ({', '.join(worse)}). Ranges: MPJPE "
            "{:.1f}-{:.1f} mm (start {:.1f}-{:.1f}), acceleration error {:.2f}-{:.2f} (start {:.2f}-{:.2f}, Butterworth "
            "{:.2f}-{:.2f}) mm/frame^2.".format(*rng("mpjpe_mm", "smoother"), *rng("mpjpe_mm", "start"),
                                               *rng("accel_mm", "smoother"), *rng("accel_mm", "start"),
                                               *rng("accel_mm", "butterworth")))


def main(run: Path) -> int:
    """Print both tables (module docstring)."""
    summary = json.loads((run / "summary.json").read_text())
    print(f"<!-- python results/smooth/readme_table.py {run} -->")
    print("| clip | smoother MPJPE | start (3 Hz fit) | best baseline | input | accel smoother / start / Butterworth "
          "| sole skate / pen. / float: smoother | Butterworth | ground deg / offset mm | gravity deg | root F % BW "
          "| GRF r L / R, peak % L / R | iterations, status | wall s | CPU s |")
    print("|" + "---|" * 15)
    for clip in summary["clips"]:
        case = clip["name"]
        if (run / "clips" / f"{case}.json").exists():
            print(case_line(run, case, summary["smoother_stages"].get(case, [])))
    print()
    print(counts(run, [c["name"] for c in summary["clips"] if (run / "clips" / f"{c['name']}.json").exists()]))
    t = summary["targets"]
    print()
    print(f"{t['passed']} of {t['total']} targets pass")
    print()
    print("| target | value | pass |")
    print("|---|---|---|")
    for target in t["targets"]:
        print(f"| {target['target']} | {target['value_text']} | {'PASS' if target['pass'] else 'FAIL'} |")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__.splitlines()[1], file=sys.stderr)
        sys.exit(2)
    sys.exit(main(Path(sys.argv[1])))
