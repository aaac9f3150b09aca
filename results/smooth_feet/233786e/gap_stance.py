"""Where deepmimic_run-relative's float comes from (no solve): the left stance inside the corpus's
whole-left-foot gap, frame by frame, from the committed run's arrays and the smoother's two fits.

Per frame of the gap and around it (the clip's 30 Hz frames): the clean left / right contact
(metrics.clean_contact per foot, as the arrays hold it), the result's vertical GRF per foot (N),
the pelvis and each foot's lowest heel / toe / mtp / ankle joint over the median lowest-foot height
of the clip (mm; clean along the true normal, the start along ``up``, the result along its plane's
normal), and the left knee angle (deg) of the clean track's 3 Hz fit, of the noisy track's plain
3 Hz fit, of its gap-filled refit (``problems.mocap.gap_fill.fill_gaps``, the smoother's start since
8eca87a), and of the source the fill copies (the right knee of the plain fit ``lag`` frames earlier;
the right knee of the clean fit at the same frame beside it), and the left leg's reach: the pelvis's
height over the lowest left heel / toe / mtp / ankle along ``up`` (mm) in the clean track, the plain
fit and the filled fit (orientation-free: no root placement enters it). Last line: the thigh and shank lengths
(mm) ``problems.mocap.lengths.estimate_lengths`` gives the noisy track and the clean one.
usage: python results/smooth_feet/233786e/gap_stance.py RUN_DIR [CASE] [FIRST LAST]
"""
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from problems.mocap import gap_fill
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.lengths import estimate_lengths
from problems.smooth import case_solve
from problems.smooth.smoother import INIT_SMOOTHNESS_S

FOOT = ("heel", "toe", "mtp", "ankle")


def main(run: Path, case: str, first: int, last: int) -> None:
    z = np.load(run / "arrays" / f"{case}-accel_where.npz")
    m = case_solve.build_case(case).motion
    fit = fit_motion(m, smoothness=INIT_SMOOTHNESS_S)
    refit, filled = gap_fill.fill_gaps(m, fit, INIT_SMOOTHNESS_S)
    clean = fit_motion(replace(m, positions=np.array(m.reference_positions), root_relative=False),
                       smoothness=INIT_SMOOTHNESS_S)
    names = list(z["names"])
    pelvis = names.index("pelvis")
    feet = {s: [names.index(f"{s}_{k}") for k in FOOT] for s in "lr"}
    knee = {s: refit.body.q_names.index(f"{s}_knee") for s in "lr"}
    print(f"{case} ({len(z['clean'])} frames at {float(z['fps']):g} Hz); filled gaps: " + ", ".join(
        f"{g.side} frames {g.first}-{g.stop - 1} from the other leg {g.lag} frames earlier (knee r {g.correlation:.3f})"
        for g in filled))
    lag = filled[0].lag if filled else 0
    rel = {}
    for key, normal in (("clean", z["true_normal"]), ("start", z["up"]), ("result", z["ground_normal"])):
        h = z[key] @ normal
        low = {s: h[:, feet[s]].min(axis=1) for s in "lr"}
        base = np.median(np.minimum(low["l"], low["r"]))
        rel[key] = {k: 1000 * (v - base) for k, v in (("pelvis", h[:, pelvis]), ("l", low["l"]), ("r", low["r"]))}
    up = np.asarray(m.up, float)

    def reach(points: np.ndarray, names_: list[str]) -> np.ndarray:
        idx = [names_.index(f"l_{k}") for k in FOOT]
        return 1000 * (points[:, names_.index("pelvis")] @ up - (points[:, idx] @ up).min(axis=1))

    reaches = [reach(np.asarray(m.reference_positions), list(m.names))] + [
        reach(f.landmarks(), list(f.body.landmark_names)) for f in (fit, refit)]
    print("frame  cL cR |  GRF L    R | pelvis clean start result | lowest L clean start result | lowest R clean start result"
          " | L knee deg clean fit filled | source R knee fit(t-lag) clean(t-lag) | L reach clean fit filled")
    for t in range(first, last + 1):
        s = t - lag
        src = (f"{np.degrees(fit.q[s, knee['r']]):5.0f} {np.degrees(clean.q[s, knee['r']]):5.0f}"
               if 0 <= s < len(fit.q) else "    -     -")
        print(f"{t:5d}  {int(z['clean_contact_left'][t]):2d} {int(z['clean_contact_right'][t]):2d} | "
              f"{np.nan_to_num(z['grf_left'][t]):5.0f} {np.nan_to_num(z['grf_right'][t]):4.0f} | "
              + " ".join(f"{rel[k]['pelvis'][t]:6.0f}" for k in ("clean", "start", "result")) + " | "
              + " ".join(f"{rel[k]['l'][t]:5.0f}" for k in ("clean", "start", "result")) + " | "
              + " ".join(f"{rel[k]['r'][t]:5.0f}" for k in ("clean", "start", "result")) + " | "
              f"{np.degrees(clean.q[t, knee['l']]):5.0f} {np.degrees(fit.q[t, knee['l']]):5.0f} "
              f"{np.degrees(refit.q[t, knee['l']]):5.0f} | {src} | " + " ".join(f"{r[t]:5.0f}" for r in reaches))
    noisy, truth = estimate_lengths(m), estimate_lengths(replace(m, positions=np.array(m.reference_positions),
                                                                 root_relative=False))
    print("lengths noisy / clean (mm): " + ", ".join(f"{k} {1000 * noisy[k]:.0f} / {1000 * truth[k]:.0f}"
                                                     for k in ("thigh", "shank")))


if __name__ == "__main__":
    a = sys.argv[1:]
    main(Path(a[0]), a[1] if len(a) > 1 else "deepmimic_run-relative",
         int(a[2]) if len(a) > 2 else 26, int(a[3]) if len(a) > 3 else 48)
