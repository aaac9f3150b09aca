"""Why gravity stays off the ground's normal on a world-frame track (issue 12 item 5; session 14).

``python results/smooth/gravity_gap/gravity_gap.py RESULT.pkl [--case deepmimic_walk-global]``: no
solve. ``RESULT.pkl`` is a pickled :class:`problems.smooth.result.SmoothResult` of the corpus case
solved as the evaluation solves it (``results/smooth_feet/53f68c3/lever_case.py CASE --pickle``;
the smoother's defaults at ``--rate 60``, one thread). The LAST stage of the solve is rebuilt as
:func:`problems.smooth.smoother.smooth_motion` builds it (same rates, observations, pose prior and
tilt prior around the start plane, the smoother's default Weights), and the energy terms are
evaluated at the result's poses and environment (checked against the result's own terms). Then,
with the poses, the ground and the contact parameters held at the result's, only the gravity
direction is moved: along the great circle from the ground's -normal through the result's
gravity (angle ``phi`` from -normal, deg; the result sits at its own phi) and across it. Printed
per phi: each term's change from phi = 0 (gravity exactly along -normal), so the pull of the
dynamics terms on gravity against (6.16)'s tie E_g = (n . dir_g + 1)^2 / (2 sigma_g^2) =
(1 - cos phi)^2 / (2 sigma_g^2) ~ phi^4 / (8 sigma_g^2): quartic in the angle, so its stiffness
vanishes at phi = 0. Last lines: the best phi of the scan with and without E_g, and the slopes.
"""

from __future__ import annotations

import argparse
import math
import pickle
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import tilt_angles
from problems.mocap.kinematic_fit import fit_motion
from problems.smooth import smoother
from problems.smooth.case_solve import build_case, default_options
from problems.smooth.ground import sole_plane
from problems.smooth.resample import observations_at, resample_poses, stage_times
from problems.smooth.stage import Stage

PHIS_DEG = (-0.6, -0.3, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0)
"""deg: gravity's angle from the ground's -normal along the great circle through the result's."""


def rotated(axis_from: np.ndarray, toward: np.ndarray, phi: float) -> np.ndarray:
    """The unit vector at angle ``phi`` (rad) from unit ``axis_from`` toward ``toward``."""
    perp = toward - (toward @ axis_from) * axis_from
    perp = perp / np.linalg.norm(perp)
    return math.cos(phi) * axis_from + math.sin(phi) * perp


def clip_relative(case: str) -> bool:
    """True for a pelvis-relative corpus case."""
    return case.endswith("-relative")


def root_force(stage: Stage, x: np.ndarray) -> np.ndarray:
    """(T-2, 3) N: the residual root force of the stage's inverse dynamics at ``x``."""
    q, theta = stage.unpack(x)
    Q = ca.DM(q.T)
    rf = stage.fns.dynamics.map(stage.T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta)[3]
    return np.asarray(rf).T


def last_stage(case: str, result) -> tuple[Stage, np.ndarray, np.ndarray, np.ndarray]:
    """(stage, p, x at the result, up) of ``result``'s last stage (module docstring)."""
    clip = build_case(case, 0)
    m = clip.motion
    opt = default_options(float(result.fps), smoother.SmoothOptions().max_iterations, 1)
    up = np.asarray(m.up, float) / np.linalg.norm(m.up)
    fit = fit_motion(m, smoothness=smoother.INIT_SMOOTHNESS_S)
    body, q_fit = fit.body, fit.q
    w = np.where(m.present, m.confidence, 0.0)
    if fit.rejected is not None:
        w = np.where(fit.rejected, 0.0, w)
    duration = (m.n_frames - 1) / m.fps
    rates = smoother.stage_rates(m.fps, opt.rate_hz, opt.staged)
    t0 = stage_times(duration, rates[0])
    tilts = tilt_angles(sole_plane(body, resample_poses(q_fit, m.t, t0, body.quaternion_offsets), up, rates[0])[0], up)
    t = stage_times(duration, rates[-1])
    stage = Stage(body, m.names, up, len(t), rates[-1], opt.weights, clip.root_relative, opt.contact,
                  opt.contact_segments, opt.max_iterations, opt.tolerance, 0, opt.hessian, threads=1,
                  tilt_prior=tilts, certify=False)
    y, wt = observations_at(m.positions, w, m.fps, t)
    par = stage.parameters(y, wt, resample_poses(q_fit, m.t, t, body.quaternion_offsets))
    c = result.contact
    theta = np.array([*tilt_angles(result.ground_normal, up), result.ground_offset,
                      *tilt_angles(-result.gravity_direction, up), math.log(c["kn"]), math.log(c["gn"]),
                      math.log(c["g_tan"])])
    return stage, par, stage.pack(result.q, theta), up


def main(argv: list[str] | None = None) -> int:
    """Print the scan (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("result", type=Path)
    ap.add_argument("--case", default="deepmimic_walk-global")
    args = ap.parse_args(argv)
    with open(args.result, "rb") as f:
        result = pickle.load(f)
    stage, par, x, up = last_stage(args.case, result)
    n, g = np.asarray(result.ground_normal, float), np.asarray(result.gravity_direction, float)
    terms = stage.terms(x, par)
    # the result's q is renormalised (SmoothResult), so its quat term is 0 rather than the solve's
    rel = {k: abs(terms[k] - result.energy[k]) / max(1.0, abs(result.energy[k])) for k in terms if k != "quat"}
    worst = max(rel, key=rel.get)
    phi_res = math.degrees(math.acos(float(np.clip(-n @ g, -1, 1))))
    sigma_g = stage.weights.sigma_g
    print(f"# python results/smooth/gravity_gap/gravity_gap.py {args.result} --case {args.case}")
    print(f"{args.case}: last stage {stage.rate_hz:g} Hz, {stage.T} frames; rebuilt terms vs the result's (but quat): largest relative "
          f"difference {rel[worst]:.1e} ({worst} {terms[worst]:.4f} against {result.energy[worst]:.4f}); mass {stage.body.total_mass:.1f} kg, sigma_g {sigma_g:g}")
    print(f"result: ground {math.degrees(math.acos(float(n @ up))):.3f} deg from up, gravity "
          f"{math.degrees(math.acos(float(-g @ up))):.3f} deg from -up, gravity vs -normal phi = {phi_res:.3f} deg; "
          f"E_g(6.16) there {(1 + n @ g) ** 2 / (2 * sigma_g ** 2):.3f}; gravity term (with the tilt prior) {terms['gravity']:.3f}")
    # the great circle from -n through g; "across": perpendicular to it, through -n
    across = np.cross(-n, g - (g @ -n) * -n)
    lines, dyn = [], {}
    keys = [k for k in terms if k != "gravity"]
    for direction, label in ((g, "along"), (across / np.linalg.norm(across), "across")):
        base = None
        for phi_deg in PHIS_DEG:
            d = rotated(-n, direction, math.radians(phi_deg))
            xx = x.copy()
            xx[-5:-3] = tilt_angles(-d, up)
            tt = stage.terms(xx, par)
            base = tt if phi_deg == 0.0 else base
            dyn[(label, phi_deg)] = (tt, (1 + n @ d) ** 2 / (2 * sigma_g ** 2))
        for phi_deg in PHIS_DEG:
            tt, eg = dyn[(label, phi_deg)]
            changed = {k: tt[k] - base[k] for k in keys if abs(tt[k] - base[k]) > 5e-4}
            rest = sum(tt[k] - base[k] for k in keys)
            lines.append(f"{label:6s} phi {phi_deg:+5.2f} deg: E_g {eg:9.3f}, other terms {rest:+9.3f} ("
                         + ", ".join(f"{k} {v:+.3f}" for k, v in changed.items()) + f"), sum {eg + rest:+9.3f}")
    print("\n".join(lines))
    rest = {p: sum(dyn[("along", p)][0][k] - dyn[("along", 0.0)][0][k] for k in keys) for p in PHIS_DEG}
    near = [p for p in PHIS_DEG if abs(p) <= 0.6]
    a2, a1, _ = np.polyfit(near, [rest[p] for p in near], 2)
    best_all = min(PHIS_DEG, key=lambda p: rest[p] + dyn[("along", p)][1])
    w8 = stage.weights
    sigma_tilt = w8.sigma_tilt if clip_relative(args.case) or w8.sigma_tilt_world is None else w8.sigma_tilt_world
    print(f"along: best phi of the scan with E_g {best_all:+.2f} deg; the other terms alone (a quadratic fit over |phi| <= "
          f"0.6 deg) are least at phi = {-a1 / (2 * a2):+.3f} deg, slope {a1:+.1f} per deg at phi = 0, curvature "
          f"{2 * a2:.0f} per deg^2; E_g's slope at the result's phi "
          f"{math.sin(math.radians(phi_res)) * (1 - math.cos(math.radians(phi_res))) / sigma_g ** 2 * math.pi / 180:.2f} "
          f"per deg, its curvature at phi = 0 zero (quartic); the tilt prior's curvature on the plane "
          f"{(math.pi / 180) ** 2 / sigma_tilt ** 2:.0f} per deg^2 (sigma {math.degrees(sigma_tilt):g} deg)")
    tilt_n, tilt_g = n - (n @ up) * up, -g - (-g @ up) * up     # horizontal parts (rad, small angles)
    gap = tilt_g - tilt_n
    print(f"tilts from up as horizontal vectors (deg): plane {np.round(np.degrees(tilt_n), 3)} (|.| "
          f"{math.degrees(np.linalg.norm(tilt_n)):.3f}), gravity {np.round(np.degrees(tilt_g), 3)} (|.| "
          f"{math.degrees(np.linalg.norm(tilt_g)):.3f}), gap {np.round(np.degrees(gap), 3)} (|.| "
          f"{math.degrees(np.linalg.norm(gap)):.3f}); cos(gap, plane tilt) "
          f"{float(gap @ tilt_n) / (np.linalg.norm(gap) * np.linalg.norm(tilt_n)):+.2f}")
    u = rotated(-n, g, math.pi / 2)
    x0 = x.copy()
    x0[-5:-3] = tilt_angles(n, up)
    print(f"mean root force along u (N; u: horizontal to -normal, toward the result's gravity; frames 0..T-3): at the "
          f"result {float(root_force(stage, x).mean(axis=0) @ u):+.2f}, with gravity along -normal "
          f"{float(root_force(stage, x0).mean(axis=0) @ u):+.2f}; m |g| sin(phi) at the result's phi "
          f"{stage.body.total_mass * STANDARD_GRAVITY * math.sin(math.radians(phi_res)):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
