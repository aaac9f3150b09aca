"""Failed rows of DIR/table.csv with a solved usable source at ladder distance <= 1 they were not laddered from."""
import sys
from pathlib import Path
from problems.gaits.table_ladder_pick import ladder_distance, laddered_from
from problems.gaits.table_touch import stage_store
grid, fields, config, store = stage_store(Path(sys.argv[1]) / "table.csv", "kneed")
rows = store.rows()
solved = {i for i, r in rows.items() if r["status"] == "solved" and "+touch:" not in r.get("candidates", "")}
pts = []
for i, r in rows.items():
    if r["status"] != "solved" and any(ladder_distance(i, s) <= 1.0 for s in solved - laddered_from(grid, r)):
        p = grid.point(i)
        pts.append(f"{p['speed_kmh']:g},{p['step_length_m']:g},{p['slope_deg']:g}")
print(";".join(pts))
