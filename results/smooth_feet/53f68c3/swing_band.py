"""Where a lever's sole skate comes from, on a smoother result pickled by lever_case.py (no solve):
the skate metric's 30 Hz pairs (problems.smooth.metrics.foot_skate_mm: sole points within 2 cm of
the result's plane at both frames) of UNLOADED feet (vertical GRF < 0.2 body weight,
foot_compare.LOADED_SHARE), per foot: the time, the foot's lowest sole height over the result's
plane at both frames (mm), its mean slide over the counted points (mm), its GRF (N), and the clean
foot's lowest sole height over the true plane (mm; the clean fit's soles, metrics.clean_soles):
a clean foot well above 2 cm there is a swing foot that the result passes through the band; the
frames where the track has none of a foot's joints (the corpus's dropped-foot gaps). Then
the height-free facts of feet_old_new.py (beside this file) for the same result
(problems.smooth.accel_where.arrays_of), to set beside a corpus run's line for the default.
usage: python results/smooth_feet/53f68c3/swing_band.py PICKLE CASE
"""
import pickle
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import feet_old_new  # noqa: E402

from problems.mocap.lengths import body_for  # noqa: E402
from problems.smooth import accel_where, case_solve, foot_compare, metrics  # noqa: E402


def main(pickled: Path, case: str) -> None:
    clip = case_solve.build_case(case)
    m = clip.motion
    with open(pickled, "rb") as f:
        r = pickle.load(f)
    plane = (np.asarray(r.ground_normal, float), float(r.ground_offset))
    t30 = np.arange(0.0, r.t[-1] + metrics.TIME_TOL_S, 1.0 / metrics.SKATE_RATE_HZ)
    soles = metrics.sample(metrics.result_soles(r, m), r.fps, t30)
    clean = metrics.clean_soles(m)[0]                  # the same 8 sole points, same order
    clean = metrics.sample(clean, m.fps, t30)
    segments = [s for s in body_for(m).contact_point_segments if s in metrics.SOLE_SEGMENTS]
    weight = r.mass_kg * metrics.G
    print(f"# python results/smooth_feet/53f68c3/swing_band.py {pickled.name} {case}  (no solve)")
    total_pairs, parts = 0, {}
    for side, seg in (("left", "l_foot"), ("right", "r_foot")):
        idx = [k for k, s in enumerate(segments) if s == seg]
        p = soles[:, idx]
        h = metrics.heights(p, plane)
        hc = metrics.heights(clean[:, idx], m.reference_ground)
        grf = metrics.sample(r.grf[side], r.fps, t30) @ plane[0]
        step = np.diff(p, axis=0)
        slide = 1000 * np.linalg.norm(step - (step @ plane[0])[..., None] * plane[0], axis=-1)
        band = (h[:-1] <= metrics.CONTACT_HEIGHT_M) & (h[1:] <= metrics.CONTACT_HEIGHT_M)
        total_pairs += int(band.sum())
        g2 = np.nan_to_num((grf[:-1] + grf[1:]) / 2)
        unloaded = g2 < foot_compare.LOADED_SHARE * weight
        rows = [k for k in range(len(band)) if band[k].any() and unloaded[k]]
        parts[side] = float(sum(slide[k][band[k]].sum() for k in rows))
        for k in rows:
            print(f"  {side:5s} {t30[k]:5.2f}-{t30[k + 1]:4.2f} s: lowest sole {1000 * h[k].min():6.1f} -> "
                  f"{1000 * h[k + 1].min():6.1f} mm, slide {slide[k][band[k]].mean():6.1f} mm ({int(band[k].sum())} pts), "
                  f"GRF {g2[k]:5.0f} N, clean foot lowest {1000 * hc[k].min():6.1f} -> {1000 * hc[k + 1].min():6.1f} mm")
    for side in ("left", "right"):
        cols = [list(m.names).index(f"{side[0]}_{k}") for k in ("ankle", "heel", "toe", "mtp")]
        gone = ~np.asarray(m.present)[:, cols].any(axis=1)
        print(f"  {side} foot's ankle/heel/toe/mtp all missing in the track (corpus gap) at "
              + (", ".join(f"{m.t[k]:.2f}" for k in np.flatnonzero(gone)) or "no frame") + " s")
    print("  unloaded part of the skate (mm per pair over all counted pairs): "
          + ", ".join(f"{s} {v / max(total_pairs, 1):.2f}" for s, v in parts.items()) + f"; {total_pairs} pairs")
    facts = feet_old_new.array_facts(accel_where.arrays_of(clip, r))
    for k, v in facts.items():
        print(f"  {k:30s} {v}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2])
