"""One-off probe of the corpus walk's ground / gravity tilt (issue 12 item 5; session 12).

``python results/smooth/tilt_probe/tilt_probe.py [--case deepmimic_walk-global]``: no solve.
The smoother's first stage (data rate) is built as :func:`problems.smooth.smoother.smooth_motion`
builds it (default options, tilt prior around the start plane), at the START poses (the 3 Hz
kinematic fit) and the start environment; then the ground normal and/or the gravity direction
are replaced by a corpus run's result (``--arrays DIR``: ``DIR/<case>-accel_where.npz``; default the committed
run's ``results/smooth/1b1d205-60hz/arrays``; ``tilt_probe_walk.txt`` was made with the arrays of run 6b87578-60hz,
in git history: ``git show d46a7d3:results/smooth/6b87578-60hz/arrays/deepmimic_walk-global-accel_where.npz``)
with the plane offset re-chosen (a scan within 80 mm of the start's, the best in 1 mm steps; the first line
re-chooses it for the start plane too, so that the tilt's lines compare with it) and each energy term is
printed against the start's: which terms gain from the result's tilt at poses that have not
moved (the pull of the tilt), and which pay.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from problems.contact.data import tilt_angles
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth import smoother
from problems.smooth.case_solve import build_case
from problems.smooth.ground import sole_plane
from problems.smooth.resample import observations_at, stage_times
from problems.smooth.stage import Stage

RUN = Path(__file__).resolve().parents[1] / "1b1d205-60hz" / "arrays"


def root_split(stage: Stage, q: np.ndarray, theta: np.ndarray, side: np.ndarray) -> str:
    """E_root's force and torque parts (1/2 sum |r / (m sigma)|^2 at the stage's rate) and the
    root force's mean and RMS along ``side`` (N) at poses ``q`` and environment ``theta``."""
    Q = ca.DM(q.T)
    _, _, _, rf, rt, _ = stage.fns.dynamics.map(stage.T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta)
    rf, rt = np.asarray(rf), np.asarray(rt)
    w8, mass = stage.weights, stage.body.total_mass
    lateral = side @ rf
    return (f"force part {0.5 * np.sum((rf / (mass * w8.sigma_rf)) ** 2):.0f}, torque part "
            f"{0.5 * np.sum((rt / (mass * w8.sigma_rtau)) ** 2):.0f}; root force sideways mean {lateral.mean():+.1f} N, "
            f"RMS {np.sqrt(np.mean(lateral ** 2)):.1f} N, vertical mean {(stage.up @ rf).mean():+.1f} N")


def main(argv: list[str] | None = None) -> int:
    """Print the terms (module docstring)."""
    p = argparse.ArgumentParser()
    p.add_argument("--case", default="deepmimic_walk-global")
    p.add_argument("--arrays", type=Path, default=RUN, help="a corpus run's arrays/ directory")
    args = p.parse_args(argv)
    clip = build_case(args.case, 0)
    m = clip.motion
    opt = smoother.SmoothOptions(threads=1)
    up = np.asarray(m.up, float) / np.linalg.norm(m.up)
    fit = fit_motion(m, smoothness=smoother.INIT_SMOOTHNESS_S)
    body, q = fit.body, fit.q
    w = np.where(m.present, m.confidence, 0.0)
    if fit.rejected is not None:
        w = np.where(fit.rejected, 0.0, w)
    t = stage_times((m.n_frames - 1) / m.fps, m.fps)
    tilts = tilt_angles(sole_plane(body, q, up, m.fps)[0], up)
    stage = Stage(body, m.names, up, len(t), m.fps, opt.weights, False, opt.contact, opt.contact_segments,
                  opt.max_iterations, opt.tolerance, 0, opt.hessian, threads=1, tilt_prior=tilts, certify=False)
    y, wt = observations_at(m.positions, w, m.fps, t)
    par = stage.parameters(y, wt, q)
    theta0, _, _ = smoother.initial_environment(stage, q, up, opt.contact_segments, opt.contact)
    run = np.load(args.arrays / f"{args.case}-accel_where.npz")
    n_res, g_res = run["ground_normal"], run["gravity"]
    base = stage.terms(stage.pack(q, theta0), par)
    pelvis = np.asarray(run["clean"])[:, 0]
    fwd = pelvis[-1] - pelvis[0]
    fwd = fwd - (fwd @ up) * up
    side = np.cross(up, fwd / np.linalg.norm(fwd))
    print(f"{args.case}: first stage {m.fps:g} Hz, {len(t)} frames, start poses; start plane "
          f"{np.degrees(np.arccos(min(1.0, float(np.asarray(m.reference_ground[0]) @ sole_plane(body, q, up, m.fps)[0])))):.2f} "
          f"deg from the true; result normal {np.round(n_res, 4)}, gravity {np.round(g_res, 4)}")
    print("start environment: " + ", ".join(f"{k} {v:.2f}" for k, v in base.items()) + f"; total {sum(base.values()):.2f}")
    for label, ground, gravity in (("start plane, offset re-chosen", False, False), ("result ground only", True, False),
                                   ("result gravity only", False, True), ("result ground and gravity", True, True)):
        best = None
        for d_mm in range(-80, 81):
            d_off = d_mm / 1000.0
            th = theta0.copy()
            th[2] = theta0[2] + d_off
            if ground:
                th[0:2] = tilt_angles(n_res, up)
            if gravity:
                th[3:5] = tilt_angles(-g_res, up)
            terms = stage.terms(stage.pack(q, th), par)
            if best is None or sum(terms.values()) < sum(best[1].values()):
                best = (d_off, terms, th.copy())
        d_off, terms, _ = best
        th = best[2]
        print(f"{label}: E_root's split: " + root_split(stage, q, th, side))
        print(f"{label} (offset {1000 * d_off:+.0f} mm from the start's): total change {sum(terms.values()) - sum(base.values()):+.2f}; "
              + ", ".join(f"{k} {terms[k] - base[k]:+.2f}" for k in base))
    return 0


if __name__ == "__main__":
    sys.exit(main())
