"""Failed rows of a KW table with solved usable sources they were never laddered from, by ladder_distance."""
import sys
from pathlib import Path
from problems.gaits.table_ladder_pick import ladder_distance, laddered_from
from problems.gaits.table_touch import stage_store
grid, fields, config, store = stage_store(Path(sys.argv[1]) / "table.csv", "kneed")
limit = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
rows = store.rows()
solved = {i for i, r in rows.items() if r["status"] == "solved" and "+touch:" not in r.get("candidates", "")}
total = 0
for i, r in sorted(rows.items()):
    if r["status"] == "solved":
        continue
    tried = laddered_from(grid, r)
    new = sorted((ladder_distance(i, s), s) for s in solved if s not in tried and ladder_distance(i, s) <= limit)
    p = grid.point(i)
    total += len(new)
    print(f"{p['speed_kmh']:g},{p['step_length_m']:g},{p['slope_deg']:g}", len(tried), [(d, tuple(round(v, 3) for v in grid.point(s).values())) for d, s in new])
print(total, "new ladders", file=sys.stderr)
