"""Failed rows whose latest ladder converged at the point with a transcription error > 1e-2 (not refined: the
stage's REFINE_BELOW) and that have a solved usable source 1 grid step away."""
import re, sys
from pathlib import Path
from problems.gaits.table_ladder_pick import ladder_distance
from problems.gaits.table_touch import stage_store
grid, fields, config, store = stage_store(Path(sys.argv[1]) / "table.csv", "kneed")
rows = store.rows()
solved = {i for i, r in rows.items() if r["status"] == "solved" and "+touch:" not in r.get("candidates", "")}
pts = []
for i, r in rows.items():
    latest = r.get("evidence", "").split(" || ")[0]
    errors = [float(e) for e in re.findall(r"transcription error ([0-9.e+-]+) on \d+ intervals, not refined", latest)]
    if r["status"] != "solved" and errors and max(errors) > 1e-2 and any(ladder_distance(i, s) <= 1.0 for s in solved):
        p = grid.point(i)
        pts.append(f"{p['speed_kmh']:g},{p['step_length_m']:g},{p['slope_deg']:g}")
print(";".join(pts))
print(len(pts), file=sys.stderr)
