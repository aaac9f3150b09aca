"""``python -m problems.smooth.diagnose``: why a smoothing stage does (not) converge, on a
small reproducible case (issue 12 item 1).

The case: the first ``--frames`` frames of a shared clip (``tests/data``) with white noise
of ``--noise`` m per coordinate (seed 0), smoothed in one stage at the data rate with
Table 6.1's deviations, optionally multiplied (``--root-factor`` on sigma_rf and
sigma_rtau, ``--torque-factor`` on every sigma_dtau). Printed: the stage's IPOPT status
and iterations, wall time, the mean joint error against the clean clip (mm; the noisy
input's beside it), the ground's tilt against the clip's ``/reference/ground`` (deg), the
energy terms and, with ``--step``, the full Gauss-Newton step at the start: each term's
change along it at step lengths 1, 1/2, ..., 1/16 against the quadratic model's prediction
(a model that predicts a decrease where the energy grows 1e4-fold is what makes IPOPT's
line search cut every step). ``--clean``: no smoothing; on the clean clip at its true
ground, the root force each contact model leaves (:func:`clean_report`).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Sequence

import casadi as ca
import numpy as np

from dynamics.gravity import STANDARD_GRAVITY
from problems.common.cli import BAD_INPUT, Parser
from problems.contact.data import tilt_angles
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion
from problems.smooth import smoother
from problems.smooth.energy import TERM_NAMES, build_energy
from problems.smooth.foot_terms import FootTerms
from problems.smooth.metrics import grf_scores
from problems.smooth.resample import observations_at, stage_times
from problems.smooth.root import root_wrench
from problems.smooth.stage import Stage
from problems.smooth.weights import GN_BOUNDS, GTAN_BOUNDS, KN_BOUNDS, SIGMA_DTAU_BY_JOINT, ContactConstants, Weights

DATA = Path(__file__).resolve().parents[2] / "tests" / "data"
CLIPS = ("deepmimic_walk", "deepmimic_run", "deepmimic_jump", "opensim_gait2354_walk")


def noisy_clip(name: str, frames: int, noise_m: float) -> tuple[Motion, Motion]:
    """(clean, noisy) first ``frames`` frames of a shared clip; noise seeded (0)."""
    m = read_motion(DATA / f"{name}.h5")
    clean = np.array(m.positions[:frames])
    noisy = clean + np.random.default_rng(0).normal(0.0, noise_m, clean.shape)
    make = lambda p: Motion(m.fps, m.up, m.source, m.names, p, subject=m.subject,  # noqa: E731
                            reference_ground=m.reference_ground)
    return make(clean), make(noisy)


def scaled_weights(root_factor: float, torque_factor: float) -> Weights:
    """Table 6.1 with sigma_rf, sigma_rtau times ``root_factor`` and sigma_dtau times
    ``torque_factor``."""
    base = Weights()
    return Weights(sigma_rf=base.sigma_rf * root_factor, sigma_rtau=base.sigma_rtau * root_factor,
                   sigma_dtau={j: v * torque_factor for j, v in SIGMA_DTAU_BY_JOINT.items()})


def step_report(stage: Stage, x: np.ndarray, p: np.ndarray) -> list[str]:
    """Lines: each term's change along the full Gauss-Newton step from x against the model."""
    f, g = stage.value_and_gradient(x, p)
    H = stage.hessian_dense(x, p)
    # unknowns the energy does not depend on (the spring law's kn, gn, g_tan under the
    # distributed contact model) have zero rows: no step there
    used = np.flatnonzero(np.abs(np.diag(H)) > 0)
    d = np.zeros_like(g)
    d[used] = -np.linalg.solve(H[np.ix_(used, used)], g[used])
    before = stage.terms(x, p)
    lines = [f"Gauss-Newton step at the start: energy {f:.6g}, max |step| {np.abs(d).max():.3g}, "
             f"Newton decrement/2 {-0.5 * g @ d:.4g}"]
    for a in (1.0, 0.5, 0.25, 0.125, 0.0625):
        after = stage.terms(x + a * d, p)
        model = a * (g @ d) + 0.5 * a * a * (d @ H @ d)
        change = sum(after.values()) - f
        lines.append(f"  step {a:<6g} energy change {change:11.4g} (model {model:11.4g}); "
                     + ", ".join(f"{k} {after[k] - before[k]:+.3g}" for k in TERM_NAMES))
    return lines


def clean_report(name: str) -> list[str]:
    """Lines: on the CLEAN clip ``name`` (its 3 Hz kinematic fit, the smoother's start; the 8 sole points, the
    clip's true ground, gravity -up, Table 6.1 at the clip's rate), the root wrench the
    motion needs without contact and what each contact model leaves of it: the spring law
    with its best kn, gn, g_tan (least squares on E_root) and the distributed model
    (:mod:`problems.smooth.forces`) without (Gaussian, may pull) and with (unilateral, the
    default) its pushing-only passes. RMS root force in % of body weight, E_root summed over
    the frames, the normal force that pulls (% of the total |normal force|); then
    :func:`foot_report` of the unilateral model."""
    clean = read_motion(DATA / f"{name}.h5")
    fit = fit_motion(clean, smoothness=smoother.INIT_SMOOTHNESS_S)
    body, q, T = fit.body, fit.q, clean.n_frames
    up = np.asarray(clean.up, float)
    normal, offset = clean.reference_ground if clean.reference_ground is not None else (up, 0.0)
    a, b = tilt_angles(np.asarray(normal, float), up)
    weight = body.total_mass * STANDARD_GRAVITY
    gravity = -STANDARD_GRAVITY * up
    Q = ca.DM(q.T)
    lines = [f"{name} (clean, {T} frames at {clean.fps:g} Hz, true ground, gravity -up):"]
    zero = np.zeros((3, len(body.contact_point_names) * (T - 2)))
    rf, _ = root_wrench(body, q, clean.fps, zero, gravity)
    lines.append(f"  no contact: RMS root force {100 * _rms(rf) / weight:.1f} % BW")
    variants = (("law", ContactConstants(model="law")),
                ("distributed Gaussian", ContactConstants(push_passes=0)),
                ("distributed unilateral", ContactConstants(foot=FootTerms())))
    for label, contact in variants:
        model = contact.model
        fns = build_energy(body, clean.names, up, clean.fps, Weights(), contact=contact,
                           contact_segments=smoother.FEET)
        mapped = fns.dynamics.map(T - 2)
        theta = np.array([a, b, float(offset), a, b, *np.log(smoother.INITIAL_CONTACT)])
        if model == "law":
            th = ca.MX.sym("th", 3)
            full = ca.vertcat(theta[:5], th)
            root = ca.sum2(mapped(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], full)[0])
            solver = ca.nlpsol("law", "ipopt", {"x": th, "f": root},
                               {"ipopt": {"print_level": 0, "sb": "yes", "max_iter": 100}, "print_time": False})
            bounds = np.log([KN_BOUNDS, GN_BOUNDS, GTAN_BOUNDS]).T
            theta[5:] = np.asarray(solver(x0=theta[5:], lbx=bounds[0], ubx=bounds[1])["x"]).ravel()
        root, _, _, _, _, fc = (np.asarray(v) for v in mapped(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta))
        rf, _ = root_wrench(body, q, clean.fps, fc, gravity)
        fn = np.asarray(normal, float) @ fc
        pull = 100 * np.clip(-fn, 0, None).sum() / max(np.abs(fn).sum(), 1e-12)
        extra = f", kn {math.exp(theta[5]):.3g}, gn {math.exp(theta[6]):.3g}, g_tan {math.exp(theta[7]):.3g}" if model == "law" else ""
        lines.append(f"  {label}: RMS root force {100 * _rms(rf) / weight:.2f} % BW, E_root {root.sum():.4g}, "
                     f"pulling normal force {pull:.1f} %{extra}")
    lines.extend(foot_report(fns, Q, theta))        # the unilateral model's, with the foot terms
    if clean.reference_grf is not None:
        lines.append(plate_report(body, fc, clean.reference_grf, up))
    return lines


def plate_report(body, fc: np.ndarray, plates, up: np.ndarray) -> str:
    """One line: each foot's vertical force of the contact forces ``fc`` (3 x Nc (T-2), N,
    as ``EnergyFunctions.dynamics`` maps them over windows t = 0..T-3) against the force
    plates (:func:`problems.smooth.metrics.grf_scores`: Pearson r, stance-peak error %).
    Window t's forces stand at frame t + 1, the centre of its second difference."""
    T = fc.shape[1] // len(body.contact_point_names) + 2
    forces = fc.reshape(3, T - 2, -1)
    segs = np.array(body.contact_point_segments)
    grf = {}
    for side, foot in (("left", "l_foot"), ("right", "r_foot")):
        g = np.zeros((T, 3))
        g[1:-1] = forces[:, :, segs == foot].sum(axis=2).T
        grf[side] = g
    s = grf_scores(grf, plates, up)
    return ("  GRF against the plates: " + ", ".join(
        f"{side} r {s[f'grf_corr_{side}']:.3f}, stance peak {s[f'grf_peak_err_{side}_pct']:.1f} % off"
        for side in ("left", "right")))


def foot_report(fns, Q, theta: np.ndarray) -> list[str]:
    """Lines: the load-weighted foot terms (:mod:`problems.smooth.foot_terms`, default
    deviations at 30 Hz) of the energy ``fns`` (built with ``ContactConstants(foot=FootTerms())``)
    at the poses ``Q`` (casadi n_q x T) and environment ``theta``: the slide and the height
    residuals' energy and the feet's force smoothness, in total and per frame (a term that is
    large at the truth is mis-specified: it moves the optimum off it)."""
    T = Q.shape[1]
    terms = FootTerms()
    e = np.asarray(fns.foot.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta))
    n_slide = 3 * (e.shape[0] // 4)                  # 3 slide residuals then 1 height per point
    lines = []
    for label, part, sigma in (("slide", e[:n_slide], terms.sigma_slide), ("height", e[n_slide:], terms.sigma_height)):
        energy = 0.5 * float(np.sum(part**2))
        lines.append(f"  foot term {label} (sigma {sigma:g} at 30 Hz): E {energy:.4g}, "
                     f"{energy / (T - 2):.3g} per frame")
    channels = np.asarray(fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta)[1])[fns.dynamics.size1_out(2):]
    if channels.size:
        energy = 0.5 * float(np.sum(np.diff(channels, axis=1) ** 2))
        lines.append(f"  foot force smoothness (sigma_dforce {terms.sigma_dforce:g} at 30 Hz, {len(channels)} channels): "
                     f"E {energy:.4g}, {energy / (T - 3):.3g} per frame")
    return lines


def _rms(force: np.ndarray) -> float:
    """RMS over frames of the norm of a (3, T) force."""
    return float(np.sqrt(np.mean(np.sum(force**2, axis=0))))


def main(argv: Sequence[str] | None = None) -> int:
    p = Parser(prog="python -m problems.smooth.diagnose", description=__doc__.splitlines()[0])
    p.add_argument("--clip", default="deepmimic_walk", choices=CLIPS, help="shared clip (tests/data)")
    p.add_argument("--frames", type=int, default=31, help="frames from the start (default %(default)s)")
    p.add_argument("--noise", type=float, default=0.02, help="noise std per coordinate, m (default %(default)s)")
    p.add_argument("--root-factor", type=float, default=1.0, help="factor on sigma_rf and sigma_rtau")
    p.add_argument("--torque-factor", type=float, default=1.0, help="factor on every sigma_dtau")
    p.add_argument("--max-iterations", type=int, default=150, help="IPOPT iterations (default %(default)s)")
    p.add_argument("--print-level", type=int, default=0, help="IPOPT print level, 0-12 (5: the iteration log)")
    p.add_argument("--step", action="store_true", help="also analyse the first Gauss-Newton step")
    p.add_argument("--clean", action="store_true",
                   help="only report, on the clean clip at its true ground, the root force each contact "
                        "model leaves (no smoothing; see clean_report)")
    args = p.parse_args(argv)
    if not (4 <= args.frames and args.noise >= 0 and args.root_factor > 0 and args.torque_factor > 0
            and args.max_iterations >= 1 and 0 <= args.print_level <= 12):
        print("error: need --frames >= 4, --noise >= 0, positive factors, --max-iterations >= 1, "
              "--print-level 0-12", file=sys.stderr)
        return BAD_INPUT
    if args.clean:
        for line in clean_report(args.clip):
            print(line)
        return 0
    clean, noisy = noisy_clip(args.clip, args.frames, args.noise)
    weights = scaled_weights(args.root_factor, args.torque_factor)
    options = smoother.SmoothOptions(rate_hz=noisy.fps, weights=weights, max_iterations=args.max_iterations,
                                     print_level=args.print_level)
    if args.step:
        _first_step(noisy, options)
    start = time.perf_counter()
    result = smoother.smooth_motion(noisy, options, progress=print)
    wall = time.perf_counter() - start
    cols = [result.joint_names.index(n) for n in clean.names]
    err = np.nanmean(np.linalg.norm(result.joints[:, cols] - clean.positions, axis=2))
    err_in = np.nanmean(np.linalg.norm(noisy.positions - clean.positions, axis=2))
    normal = clean.reference_ground[0] if clean.reference_ground is not None else np.asarray(clean.up, float)
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    tilt = math.degrees(math.acos(float(np.clip(result.ground_normal @ normal, -1, 1))))
    for s in result.stages:
        print(f"stage {s.rate_hz:g} Hz: {s.solver_status}, {s.iterations} iterations, {s.wall_time_s:.1f} s")
    print(f"status {result.status}, {wall:.1f} s; joint error {1000 * err:.1f} mm (input {1000 * err_in:.1f} mm); "
          f"ground tilt against the reference {tilt:.2f} deg")
    print("energy: " + ", ".join(f"{k} {v:.4g}" for k, v in result.energy.items()))
    return 0


def _first_step(motion: Motion, options: smoother.SmoothOptions) -> None:
    """The smoother's first stage at its start (as :func:`smoother.smooth_motion` builds it
    for data-rate output: kinematic fit, observations, initial environment), then
    :func:`step_report`."""
    fit = fit_motion(motion, smoothness=smoother.INIT_SMOOTHNESS_S)
    weights = np.where(motion.present, motion.confidence, 0.0)
    if fit.rejected is not None:
        weights = np.where(fit.rejected, 0.0, weights)
    t = stage_times((motion.n_frames - 1) / motion.fps, motion.fps)
    stage = Stage(fit.body, motion.names, motion.up, len(t), motion.fps, options.weights, motion.root_relative,
                  options.contact, options.contact_segments)
    y, w = observations_at(motion.positions, weights, motion.fps, t)
    p = stage.parameters(y, w, fit.q)
    theta, lower, upper = smoother.initial_environment(stage, fit.q, np.asarray(motion.up, float),
                                                       options.contact_segments)
    x = np.clip(stage.pack(fit.q, theta), *stage.bounds(lower, upper))
    for line in step_report(stage, x, p):
        print(line)


if __name__ == "__main__":
    raise SystemExit(main())
