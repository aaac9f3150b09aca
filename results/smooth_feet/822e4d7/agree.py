"""The gap-fill lever's whole-case solves (gap_fill_*.txt, the smoother of 822e4d7 with its fit
wrapped) against a corpus run's smoother rows (RUN/clips/CASE.json): the largest difference over
the lever files' printed metrics (3 decimals) per case. No solve.

usage: python results/smooth_feet/822e4d7/agree.py RUN
"""
import json
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
FILES = ("gap_fill_walk_jump_global.txt", "gap_fill_run_opensim_global.txt", "gap_fill_run_walk_relative.txt",
         "gap_fill_jump_opensim_relative.txt")


def main() -> None:
    run = Path(sys.argv[1])
    lever: dict[str, dict[str, float]] = {}
    case = None
    for name in FILES:
        for line in (HERE / name).read_text().splitlines():
            head = re.match(r"^(\S+) \(\d+ frames at ", line)
            if head:
                case = head.group(1)
                lever[case] = {}
                continue
            metric = re.match(r"^(\w+)\s+(\S+)\s+(-?[0-9.]+|nan)$", line)
            if case is not None and metric:
                lever[case][metric.group(1)] = float(metric.group(3))
    for case, values in sorted(lever.items()):
        row = [r for r in json.loads((run / "clips" / f"{case}.json").read_text())["rows"] if r["method"] == "smoother"][0]
        diff = max(abs(row[k] - v) for k, v in values.items() if row.get(k) is not None)
        print(f"{case:32s} largest |run - lever| over {len(values)} metrics {diff:.4f} "
              f"(MPJPE {row['mpjpe_mm']:.3f} / {values['mpjpe_mm']:.3f}, skate {row['skate_sole_mm']:.3f} / "
              f"{values['skate_sole_mm']:.3f}, float {row['float_sole_mm']:.3f} / {values['float_sole_mm']:.3f})")


if __name__ == "__main__":
    main()
