"""The exact gaits of ``bench.gaits_reach``'s speed chains at rows the committed Kneed
Walker table has failed: what the table's ladder stage can take up
(``python -m problems.gaits.table_ladder DIR --points P --sources S``).

``python -m bench.gaits_reach_table [--reach results/bench/gaits_reach.json] [--table
results/gaits/kneed/table.csv]`` prints one line per such point (speed km/h, step length
m, slope deg), each chain that found it with the intervals and transcription error
(re-simulation of the transcription's own first state, max |x(T+) - x0|) of its exact gait,
then the ``--points`` string and, as ``--sources``, the seed rows of those chains."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from bench.gaits_reach import exact
from problems.gaits.stored import read_table

ROOT = Path(__file__).resolve().parents[1]


def exact_at_failed(report: dict, table: Mapping[str, np.ndarray]) -> dict[tuple[float, float, float], list[dict]]:
    """Point -> the chains' exact gaits there (chain key, seed point, intervals,
    transcription error, cost), for the points whose table row is failed (``report``: the
    JSON of ``bench.gaits_reach``; ``table``: columns as ``problems.gaits.stored.read_table``)."""
    status = {(float(table["speed_kmh"][k]), float(table["step_length_m"][k]), float(table["slope_deg"][k])):
              str(table["status"][k]) for k in range(len(table["status"]))}
    found: dict[tuple[float, float, float], list[dict]] = {}
    for key, part in report["parts"].items():
        slope, step_m = float(part.get("slope_deg", 4.3)), float(part["step_length_m"])
        for row in part["steps"]:
            point = (float(row["speed_kmh"]), step_m, slope)
            if row.get("seed") or not exact(row) or status.get(point) != "failed":
                continue
            judged = (row.get("judge") or {}).get("status") == "solved"
            best = row["judge"] if judged else row["refined"]
            found.setdefault(point, []).append(dict(
                chain=key, seed=(float(part["seed_kmh"]), step_m, slope),
                intervals=part.get("intervals", "the seed's") if judged else row["refined"]["intervals"],
                transcription_error=best["transcription_error"], cost=row["cost"] if judged else row["refined"]["cost"]))
    return dict(sorted(found.items()))


def _point(p: tuple[float, float, float]) -> str:
    """A point as table_ladder's --points entry: 'km/h,m,deg'."""
    return ",".join(f"{v:g}" for v in p)


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (module docstring); exit 2 when an input file is missing."""
    p = argparse.ArgumentParser(prog="python -m bench.gaits_reach_table", description=__doc__.split("\n\n")[0])
    p.add_argument("--reach", type=Path, default=ROOT / "results" / "bench" / "gaits_reach.json")
    p.add_argument("--table", type=Path, default=ROOT / "results" / "gaits" / "kneed" / "table.csv")
    args = p.parse_args(argv)
    for path in (args.reach, args.table):
        if not path.is_file():
            print(f"error: {path}: no such file", file=sys.stderr)
            return 2
    found = exact_at_failed(json.loads(args.reach.read_text(encoding="utf-8")), read_table(args.table))
    for point, gaits in found.items():
        print(f"{_point(point)}: " + "; ".join(
            f"chain '{g['chain']}' from {_point(g['seed'])}: {g['intervals']} intervals, transcription "
            f"{g['transcription_error']:.2g}, cost {g['cost']:.4g}" for g in gaits))
    table = read_table(args.table)
    print(f"{len(found)} failed rows of {args.table} ({int(sum(table['status'] == 'solved'))} solved of "
          f"{len(table['status'])}) have an exact gait in {args.reach}")
    print("--points '" + ";".join(_point(q) for q in found) + "'")
    print("--sources '" + ";".join(dict.fromkeys(_point(g["seed"]) for v in found.values() for g in v)) + "'")
    return 0


if __name__ == "__main__":
    sys.exit(main())
