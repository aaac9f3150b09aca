"""Where a corpus result's float comes from, per clean contact frame (no solve).

From a run's per-frame arrays (RUN/arrays/CASE-accel_where.npz) or a pickled SmoothResult of
``--case``, through ``results/smooth_feet/e826a78/timeline.py``'s facts (height-free: heights
along the result's normal over its own stance height, the median of the lowest heel / toe / mtp
joint over its loaded frames): per clean contact frame (either foot) the lift max(0, lowest
joint of both feet over the stance height) (mm; the float metric's frames, on joints instead of
sole points), which foot is in clean contact, each foot's vertical GRF and lowest joint (result |
clean), sorted by lift; then the lift's total split into the frames without inverse dynamics
(the last two), the frames where a clean-contact foot is unloaded (GRF <= 20 N), and the rest.

usage: python results/smooth_feet/822e4d7/float_where.py SOURCE [--case CASE] [--top N]
"""
import argparse
import importlib.util
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def timeline():
    """results/smooth_feet/e826a78/timeline.py as a module."""
    spec = importlib.util.spec_from_file_location("timeline", HERE.parent / "e826a78" / "timeline.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path)
    parser.add_argument("--case")
    parser.add_argument("--top", type=int, default=12)
    args = parser.parse_args()
    tl = timeline()
    f = tl.facts(tl.load(args.source, args.case))
    contact, grf, low, low_c = f["contact"], f["grf"], f["low"], f["low_c"]
    any_contact = contact["l"] | contact["r"]
    lift = np.maximum(0.0, np.minimum(low["l"], low["r"]))
    frames = np.flatnonzero(any_contact)
    no_dynamics = ~(np.isfinite(grf["l"]) & np.isfinite(grf["r"]))
    unloaded = np.zeros(len(lift), bool)
    for s in "lr":
        unloaded |= contact[s] & (np.nan_to_num(grf[s]) <= tl.LOADED_N) & ~no_dynamics
    total = lift[frames].sum()
    print(f"{args.source}: mean lift over the {len(frames)} clean contact frames {lift[frames].mean():.2f} mm "
          f"(the float metric on joints); its total {total:.0f} mm: frames without inverse dynamics "
          f"{lift[frames][no_dynamics[frames]].sum():.0f}, a clean-contact foot unloaded "
          f"{lift[frames][unloaded[frames] & ~no_dynamics[frames]].sum():.0f}, "
          f"rest {lift[frames][~unloaded[frames] & ~no_dynamics[frames]].sum():.0f}")
    print("frame  t s  contact  lift mm | GRF L/R N | lowest L res|clean | lowest R res|clean")
    for t in sorted(frames, key=lambda k: -lift[k])[: args.top]:
        print(f"{t:5d} {t / f['fps']:5.2f}  {'L' if contact['l'][t] else '-'}{'R' if contact['r'][t] else '-'}  "
              f"{lift[t]:7.1f} | {grf['l'][t]:5.0f} {grf['r'][t]:5.0f} | {low['l'][t]:5.0f}|{low_c['l'][t]:5.0f} | "
              f"{low['r'][t]:5.0f}|{low_c['r'][t]:5.0f}")


if __name__ == "__main__":
    main()
