"""Session 14's ladder rows in the KW table, against the table before them (commit
e826a78), counted from the rows themselves
(``PYTHONPATH=. python results/gaits/kneed/ladder_s14/s14_counts.py`` from the repository
root): rows the session's ladder runs rewrote (their evidence changed), solved and failed
with their whole-search seconds, solved per slope before and after, each newly solved row
(knee sequence, mesh, transcription error, cost, max |Floquet multiplier|) and the rows
still never laddered."""

import csv
import statistics
import subprocess
from pathlib import Path

BEFORE = "e826a78"
SLOPES = (-4.3, -2.15, 0.0, 2.15, 4.3)
TABLE = Path(__file__).resolve().parents[1] / "table.csv"
key = lambda r: (float(r["speed_kmh"]), float(r["step_length_m"]), float(r["slope_deg"]))
old = {key(r): r for r in csv.DictReader(subprocess.run(
    ["git", "show", f"{BEFORE}:results/gaits/kneed/table.csv"], check=True, capture_output=True, text=True).stdout.splitlines())}
with open(TABLE, newline="", encoding="utf-8") as fh:
    rows = list(csv.DictReader(fh))
changed = [r for r in rows if r["evidence"] != old[key(r)]["evidence"]]
per = lambda table: "/".join(str(sum(r["status"] == "solved" and float(r["slope_deg"]) == s for r in table)) for s in SLOPES)
print(f"solved {sum(r['status'] == 'solved' for r in old.values())} -> {sum(r['status'] == 'solved' for r in rows)} of "
      f"{len(rows)}; by slope -4.3/-2.15/0/+2.15/+4.3: {per(old.values())} -> {per(rows)}")
for status in ("solved", "failed"):
    t = [float(r["seconds"]) for r in changed if (r["status"] == "solved") == (status == "solved")]
    if t:
        print(f"session 14 rows {status}: {len(t)}, median {statistics.median(t):.1f} s, sum {sum(t):.0f} s")
for r in sorted(changed, key=key):
    if r["status"] == "solved":
        print(f"  solved {r['speed_kmh']}/{r['step_length_m']}/{r['slope_deg']}: {r['knee_sequence']} on "
              f"{r['intervals_used']} intervals, transcription {float(r['transcription_error']):.2g}, cost "
              f"{float(r['cost']):.4g}, max |Floquet| {float(r['max_floquet']):.3g}; {r['point_method'].split(' at ')[0]}")
never = [r for r in rows if r["status"] != "solved" and "ladder retry stage from (" not in r["evidence"]]
print(f"failed rows never laddered: {len(never)}")
