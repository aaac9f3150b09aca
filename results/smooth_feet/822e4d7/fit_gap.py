"""The 3 Hz kinematic fit (the smoother's start and pose prior) of corpus cases in their whole-foot gap, before and
after gap_fill.fill_gaps, per frame: the gap foot's lowest heel/toe/mtp height along up (m -> mm, the world z; clean
ground near 0) clean | fit | filled, its mean heel/toe/mtp error, the gap knee angle (deg). No solve (two fits).
usage: PYTHONPATH=. python results/smooth_feet/822e4d7/fit_gap.py CASE [CASE ...]"""
import sys, numpy as np
from problems.smooth.case_solve import build_case
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.gap_fill import fill_gaps
from problems.smooth.smoother import INIT_SMOOTHNESS_S
import time
for case in sys.argv[1:]:
    clip = build_case(case); m = clip.motion
    fit = fit_motion(m, smoothness=INIT_SMOOTHNESS_S)
    t0=time.time()
    fit2, filled = fill_gaps(m, fit, INIT_SMOOTHNESS_S)
    print(case, clip.foot_gap, "filled", filled, f"refit {time.time()-t0:.1f} s")
    P1 = fit.landmarks(); P2 = fit2.landmarks()
    names = list(fit.body.landmark_names)
    clean = m.reference_positions
    mn = list(m.names)
    up = np.asarray(m.up, float)
    side, f0, nf = clip.foot_gap
    idx = [names.index(f"{side}_{k}") for k in ("heel","toe","mtp")]
    idc = [mn.index(f"{side}_{k}") for k in ("heel","toe","mtp")]
    kn = fit.body.coordinates.q_index(f"{side}_knee").start
    for t in range(max(f0-4,0), min(f0+nf+4, m.n_frames)):
        e1 = 1000*np.linalg.norm(P1[t, idx]-clean[t, idc], axis=1).mean()
        e2 = 1000*np.linalg.norm(P2[t, idx]-clean[t, idc], axis=1).mean()
        print(f" {t/m.fps:5.2f} low clean {1000*(clean[t,idc]@up).min():6.1f} fit {1000*(P1[t,idx]@up).min():6.1f} filled {1000*(P2[t,idx]@up).min():6.1f} | foot err fit {e1:6.1f} filled {e2:6.1f} mm | knee fit {np.degrees(fit.q[t,kn]):6.1f} filled {np.degrees(fit2.q[t,kn]):6.1f}")
    g = slice(f0, f0+nf)
    allj = [names.index(n) for n in mn]
    for lab, P, f in (("fit", P1, fit), ("filled", P2, fit2)):
        print(f"  {lab}: gap foot joints err {1000*np.linalg.norm(P[g][:, idx]-clean[g][:, idc], axis=2).mean():.1f} mm; all-joint MPJPE whole clip {1000*np.linalg.norm(P[:, allj]-clean, axis=2).mean():.2f}; fit rms {1000*f.rms:.2f}")
