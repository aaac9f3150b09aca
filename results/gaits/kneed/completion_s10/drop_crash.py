"""Drop the crashed row(s) (status 'error: ...') of the table at argv[1] so that --complete
recomputes them with the fixed judge; the dropped rows are printed (kept in the job log)."""
import csv, os, sys
from pathlib import Path
path = Path(sys.argv[1]) / "table.csv"
with open(path, newline="") as fh:
    rows = list(csv.reader(fh))
header, body = rows[0], rows[1:]
status = header.index("status")
keep = [r for r in body if not r[status].startswith("error:")]
for r in body:
    if r[status].startswith("error:"):
        print("dropped:", dict(zip(header, r)))
tmp = path.with_name(path.name + ".tmp")
with open(tmp, "w", newline="") as fh:
    w = csv.writer(fh, lineterminator="\n"); w.writerow(header); w.writerows(keep)
    fh.flush(); os.fsync(fh.fileno())
os.replace(tmp, path)
print(f"{len(body) - len(keep)} rows dropped, {len(keep)} kept")
