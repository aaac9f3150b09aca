"""The noisy-foot rule of problems.mocap.lengths (session 11) against the rule before it
(a23bf18's lengths.py, read with git show), on the smoothing corpus (python -m
problems.smooth.corpus --out DIR/corpus<seed> --seed <seed>), no solve. Measurement only.

usage: python results/smooth_feet/a23bf18/foot_rule_check.py depths|ankle|planes DIR SEEDS [CASES]
  depths: rest depths below the ankle (heel, toe, mtp), noisy - clean (mm), rest frames chosen
          with and without the ankle-height band (REST_HEIGHT_BAND), 4 world-frame clips
  ankle:  ankle height noisy - clean (mm): before (stature) and now, 8 corpus clips, first 1 s,
          2 s (the corpus clips) and whole clips (problems.smooth.corpus.build_clip)
  planes: the smoother's START plane (3 Hz kinematic fit, problems.smooth.ground.sole_plane)
          against /reference/ground: angle (deg; tilt along the horizontal axes e1, e2) and
          offset error (mm, as the evaluation scores it), lengths before / now
"""
import subprocess
import sys
import types
from dataclasses import replace
from pathlib import Path

import numpy as np

from problems.contact.data import horizontal_axes
from problems.mocap import lengths as now
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion_file import read_motion
from problems.smooth import metrics
from problems.smooth.corpus import CLEAN_CLIPS, DATA_DIR, build_clip
from problems.smooth.foot_compare import cut
from problems.smooth.ground import sole_plane
from problems.smooth.smoother import INIT_SMOOTHNESS_S

WORLD = ("deepmimic_jump-global", "deepmimic_walk-global", "deepmimic_run-global", "opensim_gait2354_walk-global")
FOOT = ("foot", "ankle_height", "heel_height", "toe_height", "mtp_height")


def before_module():
    src = subprocess.run(["git", "show", "a23bf18:problems/mocap/lengths.py"], capture_output=True, text=True,
                         check=True, cwd=Path(__file__).resolve().parents[3]).stdout
    module = types.ModuleType("lengths_a23bf18")
    exec(compile(src, "lengths_a23bf18", "exec"), module.__dict__)
    return module


def clean_of(m):
    return replace(m, positions=np.asarray(m.reference_positions), confidence=None)


def depths(root, seeds, cases):
    for band in (True, False):
        errors = []
        for case in cases:
            for s in seeds:
                m = read_motion(Path(root) / f"corpus{s}" / f"{case}.h5")
                a, b = now._rest_depths(m, height_band=band), now._rest_depths(clean_of(m), height_band=band)
                errors.append([1000 * (a.get(k, np.nan) - b.get(k, np.nan)) for k in ("heel", "toe", "mtp")])
                print(f"  band {band!s:5s} {case} s{s}: " + " / ".join(f"{e:+.0f}" for e in errors[-1]))
        e = np.array(errors)
        print(f"height band {band}: heel / toe / mtp noisy - clean mean " + " / ".join(f"{x:+.1f}" for x in np.nanmean(e, 0))
              + " mm, RMS " + " / ".join(f"{x:.1f}" for x in np.sqrt(np.nanmean(e ** 2, 0))) + f" ({len(e)} cases)")


def ankle(seeds):
    old = before_module()
    res = {}
    for name in CLEAN_CLIPS:
        clean = read_motion(DATA_DIR / f"{name}.h5")
        for variant in ("global", "relative"):
            for s in seeds:
                for secs in (1.0, 2.0, None):
                    m = build_clip(clean, name, variant, s, seconds=None if secs is None else 2.0).motion
                    m = cut(m, 1.0) if secs == 1.0 else m
                    truth = now.estimate_lengths(clean_of(m))["ankle_height"]
                    for label, rule in (("before (stature)", old), ("now (deepest rest depth)", now)):
                        res.setdefault((secs, label), []).append(1000 * (rule.estimate_lengths(m)["ankle_height"] - truth))
    for (secs, label), e in res.items():
        e = np.array(e)
        print(f"{'whole' if secs is None else f'{secs:g} s'} {label}: ankle height noisy - clean mean {e.mean():+.1f}, "
              f"RMS {np.sqrt((e ** 2).mean()):.1f}, max |.| {np.abs(e).max():.1f} mm ({len(e)} cases)")


def planes(root, seeds, cases):
    old = before_module()
    for case in cases:
        for s in seeds:
            m = read_motion(Path(root) / f"corpus{s}" / f"{case}.h5")
            up = np.asarray(m.up, float)
            e1, e2 = horizontal_axes(up)
            truth = m.reference_ground
            pelvis = np.asarray(m.reference_positions)[:, m.names.index("pelvis")]
            for label, rule in (("before", old), ("now", now)):
                lengths = rule.estimate_lengths(m)
                fit = fit_motion(m, lengths=lengths, smoothness=INIT_SMOOTHNESS_S)
                n, off = sole_plane(fit.body, fit.q, up, m.fps)
                print(f"{case} s{s} {label:6s} plane {metrics.angle_deg(n, truth[0]):.2f} deg (e1 "
                      f"{np.degrees(np.arcsin(n @ e1)):+.2f} e2 {np.degrees(np.arcsin(n @ e2)):+.2f}) offset "
                      f"{metrics.ground_offset_error_mm((n, off), truth, pelvis, pelvis):.1f} mm | "
                      + " ".join(f"{k} {1000 * lengths.get(k, 0):.0f}" for k in FOOT), flush=True)


if __name__ == "__main__":
    what, root, seeds = sys.argv[1], sys.argv[2], [int(x) for x in sys.argv[3].split(",")]
    cases = sys.argv[4].split(",") if len(sys.argv) > 4 else WORLD
    {"depths": lambda: depths(root, seeds, cases), "ankle": lambda: ankle(seeds),
     "planes": lambda: planes(root, seeds, cases)}[what]()
