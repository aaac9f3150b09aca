"""Where one gait search's time goes: ``find_gait`` of one concrete request under cProfile,
split into IPOPT solves, solver builds (exact derivatives, IPOPT instances) and the judge.

``python -m bench.gaits_profile [--slope 4.3] [--knee-sequence free]`` prints the split
(wall seconds of this one process; under load they stretch with it).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time

from problems.gaits.candidates import find_gait
from problems.gaits.request import GaitRequest

PARTS = {"IPOPT solves": ("ocp/solve.py", "solve"), "exact derivatives": ("ocp/nlp_derivatives.py", "exact_derivatives"),
         "IPOPT instances (nlpsol)": ("ocp/solve.py", "__init__"), "judge": ("problems/gaits/judge.py", "judge")}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.gaits_profile", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--slope", type=float, default=4.3, help="slope, deg (default 4.3)")
    p.add_argument("--speed", type=float, default=5.0, help="km/h (default 5)")
    p.add_argument("--step-length", type=float, default=0.7, help="m (default 0.7)")
    p.add_argument("--knee-sequence", default="free", help="one concrete knee sequence (default free)")
    args = p.parse_args(argv)
    request = GaitRequest(model="kneed", slope_deg=args.slope, speed_kmh=args.speed, step_length=args.step_length,
                          knee_sequence=args.knee_sequence)
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    gait = find_gait(request)
    profile.disable()
    wall = time.perf_counter() - start
    stats = pstats.Stats(profile).stats
    print(f"{request.knee_sequence} at {args.slope:g} deg: {gait.status}, cost {gait.solution.cost:.6g}, {wall:.1f} s")
    for label, (path, name) in PARTS.items():
        total = sum(v[3] for (file, _, func), v in stats.items() if file.endswith(path) and func == name)
        print(f"  {label}: {total:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
