"""Session 13's ladder rows in the KW table as the ladder stage left it (commit e6aeeca,
before the touch stage), counted from their evidence
(``PYTHONPATH=. python results/gaits/kneed/ladder_s13/s13_counts.py`` from the repository root): rows
and their whole-search seconds, the rung CPU cap's ends, the converged rungs' wall
seconds, the continuations run and skipped, and the failed rows never laddered with the
weighted grid distance of their nearest solved source (``table_ladder_pick.ladder_distance``)."""

import csv
import statistics
import subprocess

from bench.gaits_failures_rules import ladders
from problems.gaits.table_ladder_pick import ladder_distance

CODES = ("at gait code 9f983a895712", "at gait code eadba9d7c255")
STEPS = {"speed_kmh": 0.5, "step_length_m": 0.1, "slope_deg": 2.15}
TABLE = subprocess.run(["git", "show", "e6aeeca:results/gaits/kneed/table.csv"], check=True, capture_output=True,
                       text=True).stdout
rows = list(csv.DictReader(TABLE.splitlines()))
s13 = [r for r in rows if any(c in r["point_method"] for c in CODES)]
for status in ("solved", "failed"):
    t = [float(r["seconds"]) for r in s13 if (r["status"] == "solved") == (status == "solved")]
    print(f"session 13 rows {status}: {len(t)}, median {statistics.median(t):.1f} s, sum {sum(t):.0f} s")
latest = [lad for lad in ladders(s13) if lad.latest]
cpu = [s.seconds for lad in latest for s in lad.solves if s.status == "Maximum_CpuTime_Exceeded"]
print(f"rungs ended by the CPU cap: {len(cpu)}, wall {min(cpu):.0f}-{max(cpu):.0f} s")
print(f"converged rungs: max wall {max(s.seconds for lad in latest for s in lad.solves if s.converged):.1f} s; "
      f"on record: {max(s.seconds for lad in ladders(rows) for s in lad.solves if s.converged):.1f} s")
conts = [lad for lad in latest if lad.continuation]
print(f"continuations run: {len(conts)} ({sum(lad.row[2] > 0 for lad in conts)} uphill), with a converged rung "
      f"{sum(any(s.converged for s in lad.solves) for lad in conts)}, solved {sum(lad.end == 'solved' for lad in conts)}; "
      f"rows whose continuation the rule skipped: {sum('not tried: ' in r['evidence'] and '(problems.gaits.table_rules)' in r['evidence'] for r in s13)}")
key = lambda r: tuple(round(float(r[a]) / STEPS[a]) for a in STEPS)
solved = [key(r) for r in rows if r["status"] == "solved"]
for r in rows:
    if r["status"] != "solved" and "ladder retry stage from (" not in r["evidence"]:
        print(f"never laddered: {r['speed_kmh']}/{r['step_length_m']}/{r['slope_deg']}, nearest solved source "
              f"{min(ladder_distance(key(r), s) for s in solved):g} weighted grid steps")
