"""Can a noisy track tell a shod foot (the OpenSim walk: heel and toe are shoe markers, the
sole below every foot point) from a bare one (DeepMimic: heel and toe on the sole)? Two
candidate statistics per corpus clip (problems.smooth.corpus.build_clip, whole clips, seeds
0-7, world and pelvis-relative variants) against the clean clips'; mm, mean of both sides.

* rest order: mtp depth - heel depth below the ankle at rest (problems.mocap.lengths._rest_depths
  as the noisy rule takes them, no height band): > 0 when the heel point sits above the mtp
  joint centre (a heel marker on a shoe), < 0 on a bare heel;
* line side: median over all frames of the mtp's signed offset from the heel-toe line towards
  the ankle (perpendicular parts): > 0 when the mtp is above the heel-toe line (heel and toe
  on the sole), < 0 when the line runs above the mtp (markers on the shoe's upper).
A detector needs the OpenSim values on one side of a threshold and every DeepMimic value on the
other, on every seed. No solve. usage: python results/smooth_feet/97023ed/shod_detectors.py
"""
import numpy as np

from problems.mocap import lengths
from problems.mocap.joint_geometry import joint_track
from problems.mocap.motion_file import read_motion
from problems.smooth.corpus import CLEAN_CLIPS, DATA_DIR, build_clip

SEEDS = range(8)


def rest_order(m) -> float:
    d = lengths._rest_depths(m, height_band=False)
    return 1000 * (d.get("mtp", np.nan) - d.get("heel", np.nan))


def line_side(m) -> float:
    values = []
    for side in "lr":
        if not all(f"{side}_{n}" in m.names for n in ("heel", "toe", "mtp", "ankle")):
            continue
        h, t, p, a = (joint_track(m, f"{side}_{n}") for n in ("heel", "toe", "mtp", "ankle"))
        u = (t - h) / np.linalg.norm(t - h, axis=1, keepdims=True)
        perp = lambda x: (x - h) - np.sum((x - h) * u, 1, keepdims=True) * u  # noqa: E731
        pa = perp(a)
        s = np.sum(perp(p) * pa, 1) / np.linalg.norm(pa, axis=1)
        s = s[np.isfinite(s)]
        if len(s) > 3:
            values.append(float(np.median(s)))
    return 1000 * float(np.mean(values)) if values else float("nan")


def main() -> None:
    for stat in (rest_order, line_side):
        print(f"# {stat.__name__} (mm): clean | global seeds {SEEDS.start}-{SEEDS.stop - 1} | relative seeds")
        for name in CLEAN_CLIPS:
            clean = read_motion(DATA_DIR / f"{name}.h5")
            rows = [" ".join(f"{stat(build_clip(clean, name, v, s).motion):+4.0f}" for s in SEEDS)
                    for v in ("global", "relative")]
            print(f"{name:22s} {stat(clean):+4.0f} | {rows[0]} | {rows[1]}", flush=True)


if __name__ == "__main__":
    main()
