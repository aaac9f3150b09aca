"""Per-frame contact timeline of smoother results of one corpus case, side by side (no solve).

Each SOURCE is a corpus run's per-frame arrays (RUN/arrays/CASE-accel_where.npz, written by
``python -m problems.smooth.evaluation``) or a pickled SmoothResult of ``--case``
(results/smooth_feet/53f68c3/lever_case.py --pickle; its arrays are made as the evaluation
makes them, problems.smooth.accel_where.arrays_of). Height-free (the arrays hold the plane's
normal, not its offset): heights are along the result's normal, relative to the result's own
stance height (the median over its loaded frames, vertical GRF > 20 N, of the lowest heel / toe /
mtp joint); the clean clip's along the true normal relative to its own contact frames'.

Per frame (the clip's frames): the clean contact per foot (L/R: 1 in contact), the result's
vertical GRF per foot (N), the pelvis height over its stance height (mm, result | clean), each
foot's lowest joint over the stance height (mm, result | clean). Summary per source: the clean
contact frames the result leaves unloaded (per foot), the mean over the clean contact frames of
max(0, lowest joint over the stance height) (mm; the float metric's frames, on joints), the
frames of the last unloaded run before the clip's end, the pelvis height range (mm).

usage: python results/smooth_feet/e826a78/timeline.py SOURCE [SOURCE ...] [--case CASE] [--frames]
"""
import argparse
import pickle
from pathlib import Path

import numpy as np

LOADED_N = 20.0
FOOT = ("heel", "toe", "mtp")


def load(source: Path, case: str | None) -> dict:
    """The per-frame arrays of a .npz, or of a pickled SmoothResult of ``case``."""
    if source.suffix == ".npz":
        with np.load(source) as f:
            return {k: f[k] for k in f.files}
    from problems.smooth.accel_where import arrays_of
    from problems.smooth.case_solve import build_case
    if case is None:
        raise SystemExit(f"{source}: a pickle needs --case")
    with open(source, "rb") as f:
        result = pickle.load(f)
    return arrays_of(build_case(case), result)


def lowest(points: np.ndarray, names: list, side: str, n: np.ndarray) -> np.ndarray:
    """(T,) mm: the foot's lowest heel / toe / mtp joint along ``n``."""
    idx = [names.index(f"{side}_{k}") for k in FOOT]
    return 1000 * (points[:, idx] @ n).min(axis=1)


def facts(z: dict) -> dict:
    """Per-frame timeline and summary of one source's arrays."""
    names = list(z["names"])
    n, tn = np.asarray(z["ground_normal"], float), np.asarray(z["true_normal"], float)
    r, c = np.asarray(z["result"]), np.asarray(z["clean"])
    grf = {s: np.asarray(z[f"grf_{w}"], float) for s, w in (("l", "left"), ("r", "right"))}
    contact = {s: np.asarray(z[f"clean_contact_{w}"], bool) for s, w in (("l", "left"), ("r", "right"))}
    low = {s: lowest(r, names, s, n) for s in "lr"}
    low_c = {s: lowest(c, names, s, tn) for s in "lr"}
    both = np.minimum(low["l"], low["r"])
    both_c = np.minimum(low_c["l"], low_c["r"])
    loaded = np.nan_to_num(grf["l"]) + np.nan_to_num(grf["r"]) > LOADED_N
    stance = float(np.median(both[loaded]))
    stance_c = float(np.median(both_c[contact["l"] | contact["r"]]))
    pel = 1000 * r[:, names.index("pelvis")] @ n - stance
    pel_c = 1000 * c[:, names.index("pelvis")] @ tn - stance_c
    any_contact = contact["l"] | contact["r"]
    lift = np.maximum(0.0, both - stance)
    defined = np.isfinite(grf["l"]) & np.isfinite(grf["r"])
    end = len(loaded)
    while end > 0 and not defined[end - 1]:
        end -= 1
    k = end
    while k > 0 and not loaded[k - 1]:
        k -= 1
    return {"fps": float(z["fps"]), "contact": contact, "grf": grf, "pel": pel, "pel_c": pel_c,
            "low": {s: low[s] - stance for s in "lr"}, "low_c": {s: low_c[s] - stance_c for s in "lr"},
            "unloaded": {s: (int((contact[s] & ~(np.nan_to_num(grf[s]) > LOADED_N) & defined).sum()),
                             int((contact[s] & defined).sum())) for s in "lr"},
            "lift_mm": float(lift[any_contact].mean()), "end_unloaded": (k, end - 1) if k < end else None,
            "pelvis_range": (float(np.ptp(pel)), float(np.ptp(pel_c)))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="+", type=Path)
    parser.add_argument("--case")
    parser.add_argument("--frames", action="store_true", help="print the per-frame table")
    args = parser.parse_args()
    all_facts = [facts(load(s, args.case)) for s in args.sources]
    for s, f in zip(args.sources, all_facts):
        end = f["end_unloaded"]
        print(f"{s}: unloaded clean contact frames L {f['unloaded']['l'][0]}/{f['unloaded']['l'][1]}, "
              f"R {f['unloaded']['r'][0]}/{f['unloaded']['r'][1]}; mean lift of the lowest foot joint over the "
              f"stance height in clean contact frames {f['lift_mm']:.1f} mm; last unloaded run before the end "
              + (f"frames {end[0]}-{end[1]} ({(end[1] - end[0] + 1) / f['fps']:.2f} s)" if end else "none")
              + f"; pelvis height range {f['pelvis_range'][0]:.0f} mm (clean {f['pelvis_range'][1]:.0f})")
    if not args.frames:
        return
    print("frame  L R | per source: GRF L/R N, pelvis mm res|clean, lowest L res|clean, lowest R res|clean")
    f0 = all_facts[0]
    for t in range(len(f0["pel"])):
        line = f"{t:5d}  {int(f0['contact']['l'][t])} {int(f0['contact']['r'][t])}"
        for f in all_facts:
            line += (f" | {f['grf']['l'][t]:5.0f} {f['grf']['r'][t]:5.0f}  {f['pel'][t]:4.0f}|{f['pel_c'][t]:4.0f}"
                     f"  {f['low']['l'][t]:4.0f}|{f['low_c']['l'][t]:4.0f}  {f['low']['r'][t]:4.0f}|{f['low_c']['r'][t]:4.0f}")
        print(line)


if __name__ == "__main__":
    main()
