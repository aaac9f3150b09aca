"""Physically realistic smoothing of a motion (thesis ch. 6, SPEC section 6):
:func:`smooth_motion`.

Procedure:

1. **Kinematic fit** of the input (:func:`problems.mocap.kinematic_fit.fit_motion`, smoothed
   at 3 Hz, ``INIT_SMOOTHNESS_S``): robust,
   outlier-gated, gaps of frames or joints filled by its smoothness term, joints the file
   never has (e.g. the feet) held at the neutral pose. For a pelvis-relative input
   (``Motion.root_relative``) the root is then placed by :func:`planted_root`: the lower
   foot's ankle at the body's ankle height over the ground, that foot not sliding.
2. **Environment** theta (ground by two tilts of ``up`` and an offset, gravity by two tilts,
   kn, gn, g_tan): the ground is the robust plane through the planted soles of the fit
   (:mod:`problems.smooth.ground`), gravity along -up (both freed in step 3); kn, gn, g_tan
   matter only to the spring law (:func:`initial_environment`).
3. **Full energy** (:mod:`problems.smooth.energy`) over poses and theta, in stages from the
   data rate doubling up to the output rate, each initialised by a cubic spline through the
   previous one's poses (:mod:`problems.smooth.resample`: the thesis's slerp zig-zags the
   accelerations; on 0.5 s of the walk the 60 Hz stage started at energy 1.18e6 from the
   slerped 30 Hz solution, 2.5e4 from the spline, and took 102 / 51 iterations).
   Observations sit on the stage frame nearest to them; the weak pose prior pulls the joints toward the kinematic fit at the stage's frames. A
   stage that stalls with decrease still promised is restarted (``RESTARTS``). The result is
   "solved" when the LAST stage's optimum is certified (the exact Newton decrement,
   :mod:`problems.smooth.stage`); earlier stages only start the next one (first 0.5 s of
   deepmimic_walk-global to 60 Hz: the 30 Hz stage ends 0.223 against its tolerance 0.178,
   the 60 Hz stage from it is certified in 10 iterations), and each stage's status is reported.

Contact is limited by default to the 8 sole points (``SmoothOptions.contact_segments``): the
exact Hessian of the inverse dynamics is the cost of every iteration, and the other 80
points (rings at the distal ends of the other segments) touch the ground only in motions
this package does not have data for (pass ``None`` for all 88).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from problems.mocap.gap_fill import fill_gaps
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion import Motion
from problems.contact.data import tilt_angles
from problems.smooth.assemble import assemble_result
from problems.smooth.blas import blas_threads
from problems.smooth.end_frames import continued, extended_times, trim
from problems.smooth.energy import THETA_NAMES, environment
from problems.smooth.foot_terms import FootTerms
from problems.smooth.ground import sole_plane
from problems.smooth.resample import observations_at, resample_poses, stage_times
from problems.smooth.result import SmoothResult, StageReport
from problems.smooth.root import FEET, planted_root
from problems.smooth.stage import POLISH_ITERATIONS, THREADS, Stage, StageSolution
from problems.smooth.weights import (CALIBRATED_SIGMA_DTAU_ARMS, GN_BOUNDS, GTAN_BOUNDS, KN_BOUNDS, SIGMA_DTAU_BY_JOINT,
                                     SIGMA_G_TIE_WORLD, SIGMA_TILT, SIGMA_TILT_WORLD, SUPPORT_SPEED, SUPPORT_WEIGHT,
                                     ContactConstants, Weights)

MIN_FRAMES = 4
"""Fewest input frames (the torque-smoothness term needs two inverse-dynamics frames)."""
MIN_JOINTS_PER_FRAME = 3
MIN_USABLE_FRACTION = 0.25
"""A frame is usable with >= 3 observed joints; this fraction of frames (and MIN_FRAMES) must be."""
TILT_BOUND = math.radians(30.0)
OFFSET_RANGE = 0.25
"""m: the ground offset stays within this of the start plane's."""
INITIAL_CONTACT = (10.0, 2.0, 2.0)
"""kn, gn, g_tan before the environment fit."""
INIT_SMOOTHNESS_S = 1.0 / (2 * math.pi * 3.0)
"""Time constant (s) of the kinematic fit that initialises the poses and is the pose
prior's target: half power at 3 Hz. Chosen on the training clip of
:mod:`problems.smooth.calibrate` (its round-trip corruption, smoothed at 30 Hz with the
default options): 3 Hz gives MPJPE 15.8 mm / acceleration error 12.4 mm/frame^2
(Butterworth 16.1 / 11.6), 6 Hz 14.7 / 16.8 (with sigma_e 5 mm); the 6 Hz fit alone has
an acceleration error of 18.2, the 3 Hz fit 10.3."""
CALIBRATED_SIGMA_E = 0.015
"""m: the robust data term's sigma_e, the maximum-likelihood noise of the training clip
(``python -m problems.smooth.calibrate``: 0.01499 m); Table 6.1's 5 mm makes the poses chase
2-5 cm noise (training clip: accel error 16.9 against 12.4 mm/frame^2). The calibrated torque
deviations were tried and not kept: 15.3 mm / 16.2 mm/frame^2, stage not converged."""
RESTARTS = 2
"""Restarts of a stage IPOPT ends on its stall test while Gauss-Newton promises > tolerance."""
CALIBRATED_SIGMA_PDOT = 0.8
"""m/s at 30 Hz: sigma_pdot of (6.13), the maximum-likelihood value at the training clip's
truth (``python -m problems.smooth.calibrate``: 0.8085; real soles roll at heel strike and
push-off, near the ground). Table 6.1's 0.05 makes the term 1.4e4 at the truth and the
solver lowers the plane under the feet to escape it (training clip, one-off runs: float
20.4 mm, ground 2.3 deg off; with 0.8: 11.1 mm, 0.62 deg, MPJPE 15.8 -> 14.2 mm)."""
CALIBRATED_SIGMA_DTAU_PRON = 0.15
"""N m/kg per frame at 30 Hz: sigma_dtau (6.10) of the two ankle-pronation torques, the
maximum-likelihood value at the training clip's truth with the default contact constants
(``python -m problems.smooth.calibrate``: left 0.1488, right 0.1449); shoulders and elbows:
``weights.CALIBRATED_SIGMA_DTAU_ARMS``; the rest Table 6.1's. Why: Table 6.1's 0.001 fits
the thesis's spring law (forces a function of the foot's pose); here the forces are
allocated in closed form to cancel the root wrench (:mod:`problems.smooth.forces`), the
centre of pressure moves across the sole frame to frame and the pronation joint carries
that moment. With 0.001 the term was 3.3e6 + 1.5e6 at the truth (first second of the
OpenSim walk, 30 Hz: 99 % of E_smooth), the energy preferred a wrong motion and the stage
never converged; with 0.15-0.16 (no touch factor) that second and the DeepMimic walk with
1.5 cm noise converged in 43-51 iterations instead of not in 60 (touch factor 1 cm and
0.10: 70 iterations, stopped with 1.9e-3 of the energy still promised)."""
CONTINUATION_ZETA = 100.0
"""First second of the corpus clip, one 30 Hz stage from the 3 Hz fit, without -> with a first
pass at steepness 100 (then the default 300; 150 iterations each, code 4ccac8f): walk-global
E 4187 -> 3825, MPJPE 47.4 -> 45.0 mm, accel 29.1 -> 20.4, skate 8.0 -> 6.7, float 12.4 -> 4.6
mm; run-global E 5042 -> 4738, MPJPE 47.3 -> 45.8, accel 43.4 -> 41.1, skate 9.3 -> 11.7."""
CONTINUATION_ITERATIONS = 60
BLAS_THREADS = 1
"""OpenBLAS threads during a run: the per-window products are small, the worker threads only
cost (0.5 s of the run to 120 Hz, afbe051, the same energy to the last digit: 143.8 s CPU with
OpenBLAS's default threads, 48.9 s with one; results/bench/smooth_levers_blas_*)."""


class SmoothInputError(ValueError):
    """A motion that cannot be smoothed (too short, too sparse); the message is one line."""


@dataclass(frozen=True)
class SmoothOptions:
    """Settings of :func:`smooth_motion`.

    rate_hz: output frame rate (Hz); the last stage runs at it.
    weights: Table 6.1 (given at ``weights.rate_hz`` = 30 Hz, rescaled to every stage) with
        the data term's sigma_e, the tangential-speed term's sigma_pdot and the ankle
        pronation's sigma_dtau calibrated (``CALIBRATED_SIGMA_E``, ``CALIBRATED_SIGMA_PDOT``,
        ``CALIBRATED_SIGMA_DTAU_PRON``), the shoulders' and elbows' sigma_dtau calibrated
        (``weights.CALIBRATED_SIGMA_DTAU_ARMS``) and the support term on pelvis-relative tracks
        (``SUPPORT_WEIGHT``, not in the thesis) and the ground tilt prior around the start plane
        (``weights.SIGMA_TILT``, ``SIGMA_TILT_WORLD`` on world-frame tracks; not in the thesis) and, on
        world-frame tracks, gravity tied to the normal at second order (``SIGMA_G_TIE_WORLD``, not in the thesis).
    contact: the contact law's fixed constants, with the load-weighted foot terms on
        (:mod:`problems.smooth.foot_terms`, not in the thesis: a loaded sole point does not
        slide and sits on the plane); contact_segments: segments whose contact points carry
        contact forces and enter E_p, E_pdot (None: all 88 points).
    max_iterations, print_level: IPOPT per solve (a stage's iterations are the sum over its
        solves: the first stage's continuation pass, the stage's solve, at most ``RESTARTS``
        restarts); tolerance: IPOPT's acceptable level
        (``acceptable_obj_change_tol``) and the certificate's: a stage has converged only
        where the exact Newton decrement (the exact Hessian positive definite there)
        certifies a local minimum to this (relative) tolerance (:mod:`problems.smooth.stage`).
    polish, polish_iterations: the last stage's second phase where the Gauss-Newton run ended
        uncertified, and its cap: IPOPT with the ``exact`` (the command's default) or ``projected``
        Hessian, or ``newton`` (:mod:`problems.smooth.polish`) (None: none; then ``RESTARTS`` restarts).
    hessian: "gauss-newton" (default: E_root and E_smooth by J^T Q J, every other term
        exact) or "exact" (:mod:`problems.smooth.stage`).
    root_relative: override ``Motion.root_relative`` (None: take the motion's).
    staged: refine from the data rate up (False: one stage at ``rate_hz``).
    continuation_zeta, continuation_iterations: the first stage is solved first with the contact's gate_zeta
        and touch_zeta at this steepness (1/m, at most this many IPOPT iterations), then at theirs from
        there (None: once; ``CONTINUATION_ZETA`` says why; 30 measured, not faster: results/bench/smooth_levers.md).
    threads: threads the Hessian blocks are evaluated on (:class:`problems.smooth.stage.Stage`; the result
        does not depend on it; 1 for runs that share the machine).
    blas_threads: threads of every OpenBLAS in the process (numpy's, scipy's, casadi's for IPOPT's
        MUMPS) during the run (:func:`problems.smooth.blas.blas_threads`; None: leave them), ``BLAS_THREADS``.
    fill_foot_gaps: refit the kinematic fit (the start and the pose prior) with each whole-foot gap's
        knee and ankle hinges pulled towards the other leg's (:func:`problems.mocap.gap_fill.fill_gaps`;
        not in the thesis; the default since session 15 after smooth-feet's whole-case measurement,
        ``results/smooth_feet/822e4d7/``: walk-global sole skate 20.9 -> 8.1 mm; False: the fit as it is).
    contact_split: the inverse dynamics' Jacobian and exact second-order blocks through the closed-form
        contact forces (:mod:`problems.smooth.split_blocks`; the same blocks to rounding, not bit for bit;
        a measured option, not the default: results/bench/smooth_split.md).
    end_frames: frames past the clip's end, poses without data, so that the forward-difference inverse
        dynamics covers the last real frames (:mod:`problems.smooth.end_frames`; 0, the default: none).
    """

    rate_hz: float = 120.0
    weights: Weights = field(default_factory=lambda: Weights(
        sigma_e=CALIBRATED_SIGMA_E, sigma_pdot=CALIBRATED_SIGMA_PDOT, a_support=SUPPORT_WEIGHT, sigma_tilt=SIGMA_TILT,
        sigma_dtau={**SIGMA_DTAU_BY_JOINT, "l_ankle_pron": CALIBRATED_SIGMA_DTAU_PRON,
                    "r_ankle_pron": CALIBRATED_SIGMA_DTAU_PRON,
                    **{f"{side}_{joint}": value for joint, value in CALIBRATED_SIGMA_DTAU_ARMS.items()
                       for side in "lr"}}, support_speed=SUPPORT_SPEED, sigma_tilt_world=SIGMA_TILT_WORLD,
        sigma_g_tie_world=SIGMA_G_TIE_WORLD))
    contact: ContactConstants = field(default_factory=lambda: ContactConstants(foot=FootTerms()))
    contact_segments: tuple[str, ...] | None = FEET
    max_iterations: int = 150
    tolerance: float = 1e-4
    print_level: int = 0
    hessian: str = "gauss-newton"

    root_relative: bool | None = None
    staged: bool = True
    threads: int = THREADS
    continuation_zeta: float | None = CONTINUATION_ZETA
    continuation_iterations: int = CONTINUATION_ITERATIONS
    polish: str | None = None
    polish_iterations: int = POLISH_ITERATIONS
    blas_threads: int | None = BLAS_THREADS
    contact_split: bool = False
    fill_foot_gaps: bool = True
    end_frames: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.rate_hz, (int, float)) and math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number of Hz, got {self.rate_hz!r}")
        if self.max_iterations < 1 or self.continuation_iterations < 1 or not self.tolerance > 0:
            raise ValueError("max_iterations and continuation_iterations must be >= 1 and tolerance positive")
        if not (isinstance(self.threads, int) and self.threads >= 1):
            raise ValueError(f"threads must be an integer >= 1, got {self.threads!r}")
        if not (self.blas_threads is None or (isinstance(self.blas_threads, int) and self.blas_threads >= 1)):
            raise ValueError(f"blas_threads must be None or an integer >= 1, got {self.blas_threads!r}")
        if not (isinstance(self.end_frames, int) and 0 <= self.end_frames <= 2):
            raise ValueError(f"end_frames must be 0, 1 or 2, got {self.end_frames!r}")
        if self.contact_split and self.contact.model == "law":
            raise ValueError("contact_split needs the distributed contact model, not the law")


def check_input(motion: Motion) -> None:
    """Raise :class:`SmoothInputError` for a motion too short or too sparse to smooth."""
    T = motion.n_frames
    if T < MIN_FRAMES:
        raise SmoothInputError(f"too short to smooth: {T} frame(s) at {motion.fps:g} Hz "
                               f"(the energy needs at least {MIN_FRAMES})")
    usable = int(np.sum(np.sum(motion.present, axis=1) >= MIN_JOINTS_PER_FRAME))
    if usable < max(MIN_FRAMES, MIN_USABLE_FRACTION * T):
        raise SmoothInputError(f"too sparse to smooth: only {usable} of {T} frames have "
                               f"{MIN_JOINTS_PER_FRAME} or more observed joints "
                               f"(need {max(MIN_FRAMES, math.ceil(MIN_USABLE_FRACTION * T))})")


def stage_rates(data_hz: float, out_hz: float, staged: bool = True) -> list[float]:
    """The data rate doubling up to the output rate (the last stage at the output rate)."""
    if not staged or data_hz >= out_hz:
        return [float(out_hz)]
    rates = [float(data_hz)]
    while rates[-1] * 2 < out_hz * (1 - 1e-9):
        rates.append(rates[-1] * 2)
    rates.append(float(out_hz))
    return rates


def initial_environment(stage: Stage, q: np.ndarray, up: np.ndarray, segments,
                        contact: ContactConstants = ContactConstants()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(theta, lower, upper) before the full energy: the ground is the robust plane through
    the planted soles of the poses ``q`` (:func:`problems.smooth.ground.sole_plane`),
    gravity along -``up``; the spring law's kn, gn, g_tan (``ContactConstants(model="law")``)
    then minimise E_root with the plane and the poses fixed, the distributed model's are
    unused and held fixed (lower = upper). ``segments``: the contact segments (unused: the
    plane is fitted to the feet's soles). Bounds for all stages: tilts within 30 deg,
    the offset within 0.25 m of the start."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    normal, offset = sole_plane(stage.body, q, up, stage.rate_hz)
    a, b = tilt_angles(normal, up)
    theta0 = np.array([a, b, offset, 0.0, 0.0, *np.log(INITIAL_CONTACT)])
    lower = np.array([-TILT_BOUND, -TILT_BOUND, offset - OFFSET_RANGE, -TILT_BOUND, -TILT_BOUND,
                      *np.log([KN_BOUNDS[0], GN_BOUNDS[0], GTAN_BOUNDS[0]])])
    upper = np.array([TILT_BOUND, TILT_BOUND, offset + OFFSET_RANGE, TILT_BOUND, TILT_BOUND,
                      *np.log([KN_BOUNDS[1], GN_BOUNDS[1], GTAN_BOUNDS[1]])])
    if contact.model != "law":
        lower[5:], upper[5:] = theta0[5:], theta0[5:]
        return theta0, lower, upper
    T = stage.T
    Q = ca.DM(q.T)
    theta = ca.MX.sym("theta", len(THETA_NAMES))
    _, _, _, rf, rt, _ = stage.fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta)
    w8, mass = stage.weights, stage.body.total_mass
    r = ca.vertcat(ca.vec(rf) / (mass * w8.sigma_rf), ca.vec(rt) / (mass * w8.sigma_rtau))
    residual = ca.Function("environment_residual", [theta], [r, ca.jacobian(r, theta)])
    free = np.array([5, 6, 7])

    def full(z: np.ndarray) -> np.ndarray:
        th = theta0.copy()
        th[free] = z
        return th

    fit = least_squares(lambda z: np.asarray(residual(full(z))[0]).ravel(), theta0[free],
                        jac=lambda z: np.asarray(residual(full(z))[1])[:, free],
                        bounds=(lower[free], upper[free]), method="trf", x_scale="jac", max_nfev=100)
    theta1 = np.clip(full(fit.x), lower, upper) if np.isfinite(fit.cost) else theta0
    return theta1, lower, upper


def smooth_motion(motion: Motion, options: SmoothOptions = SmoothOptions(),
                  progress: Callable[[str], None] | None = None) -> SmoothResult:
    """Smooth ``motion`` (module docstring) with every OpenBLAS on ``options.blas_threads``
    threads. Never raises on a solver failure (the result says status "failed" and why);
    raises :class:`SmoothInputError` for input that cannot be smoothed."""
    with blas_threads(options.blas_threads):
        return _smooth(motion, options, progress or (lambda line: None))


def _smooth(motion: Motion, options: SmoothOptions, say: Callable[[str], None]) -> SmoothResult:
    """:func:`smooth_motion`'s procedure (the module docstring), progress lines to ``say``."""
    check_input(motion)
    root_relative = motion.root_relative if options.root_relative is None else bool(options.root_relative)
    up = np.asarray(motion.up, float)
    start = time.perf_counter()
    fit = fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
    if options.fill_foot_gaps:
        # whole-foot gaps' lower-leg hinges refitted towards the other leg's (problems.mocap.gap_fill)
        fit = fill_gaps(motion, fit, INIT_SMOOTHNESS_S)[0]
    body = fit.body
    q_fit = fit.q.copy()
    if root_relative:
        q_fit[:, 0:3] = planted_root(body, q_fit, up, motion.fps)
    say(f"kinematic fit: {motion.n_frames} frames, RMS {1000 * fit.rms:.1f} mm, "
        f"{time.perf_counter() - start:.1f} s")
    duration = (motion.n_frames - 1) / motion.fps
    weights = np.where(motion.present, motion.confidence, 0.0)
    if fit.rejected is not None:
        weights = np.where(fit.rejected, 0.0, weights)
    q, t_prev = q_fit, motion.t
    theta = lower = upper = tilts = None
    reports: list[StageReport] = []
    failures: list[str] = []
    stage = solution = p = None
    rates = stage_rates(motion.fps, options.rate_hz, options.staged)
    for k, rate in enumerate(rates):
        t_stage = stage_times(duration, rate)
        if len(t_stage) < MIN_FRAMES:
            raise SmoothInputError(f"too short to smooth: {duration:.3f} s gives {len(t_stage)} frames "
                                   f"at {rate:g} Hz (need {MIN_FRAMES})")
        n_end = options.end_frames
        q = continued(resample_poses(q, t_prev, t_stage, body.quaternion_offsets), n_end, body.quaternion_offsets)
        built = time.perf_counter()
        # only the last stage's optimum is the result: it alone is certified (the exact blocks
        # cost 8 s CPU to build per stage); an earlier one stops on its Gauss-Newton decrement
        last = k == len(rates) - 1
        if tilts is None:
            # the start plane (the environment's start, initial_environment), also the tilt prior's centre
            tilts = tilt_angles(sole_plane(body, q[:len(t_stage)], up, rate)[0], up)
        stage = Stage(body, motion.names, up, len(t_stage) + n_end, rate, options.weights, root_relative,
                      options.contact, options.contact_segments, options.max_iterations,
                      options.tolerance, options.print_level, options.hessian, threads=options.threads,
                      tilt_prior=tilts, certify=last, polish=options.polish if last else None,
                      polish_iterations=options.polish_iterations, split=options.contact_split)
        y, w = observations_at(motion.positions, weights, motion.fps, t_stage)
        y, w = np.pad(y, ((0, n_end), (0, 0), (0, 0))), np.pad(w, ((0, n_end), (0, 0)))   # end frames: no data
        p = stage.parameters(y, w, continued(resample_poses(q_fit, motion.t, t_stage, body.quaternion_offsets), n_end,
                                             body.quaternion_offsets))
        if theta is None:
            theta, lower, upper = initial_environment(stage, q, up, options.contact_segments, options.contact)
            say(f"environment: ground tilt {_tilt_deg(theta, up):.2f} deg, offset {theta[2]:.3f} m, "
                f"kn {math.exp(theta[5]):.2f}, {time.perf_counter() - built:.1f} s")
        start_q, start_theta, before = q, theta, 0
        if k == 0 and options.continuation_zeta is not None:
            # the first stage starts far from its optimum: first with the contact's distance gate
            # and touch factor flatter (SmoothOptions.continuation_zeta), then from there
            soft = Stage(body, motion.names, up, len(t_stage) + n_end, rate, options.weights, root_relative,
                         replace(options.contact, gate_zeta=options.continuation_zeta,
                                 touch_zeta=options.continuation_zeta), options.contact_segments,
                         min(options.max_iterations, options.continuation_iterations), options.tolerance,
                         options.print_level, options.hessian, threads=options.threads, tilt_prior=tilts,
                         certify=False, polish=None, split=options.contact_split)
            first = _solve(soft, q, theta, p, lower, upper)
            start_q, start_theta, before = first.q, first.theta, first.iterations
        solution = _solve(stage, start_q, start_theta, p, lower, upper)
        solution = replace(solution, iterations=solution.iterations + before)
        for _ in range(RESTARTS):
            if solution.success or solution.status != "Solved_To_Acceptable_Level" or options.polish is not None:
                break
            # IPOPT stopped on its objective-stall test while the Gauss-Newton model still
            # promises a decrease: continue from where it stopped (a fresh barrier and line
            # search), counting every iteration
            again = _solve(stage, solution.q, solution.theta, p, lower, upper)
            solution = replace(again, iterations=solution.iterations + again.iterations,
                               wall_time=solution.wall_time + again.wall_time)
        if not solution.success and last:
            # the result is the last stage's optimum: it must be certified; an earlier stage only
            # starts the next (like the continuation pass), and its status is in the report
            failures.append(f"stage {k + 1} ({rate:g} Hz): {solution.status}, not a certified minimum "
                            f"({solution.decrement} Newton decrement {solution.remaining:.3g}, tolerance "
                            f"{options.tolerance * max(1.0, abs(sum(solution.energy.values()))):.3g})")
        q, theta, t_prev = solution.q[:len(t_stage)], solution.theta, t_stage
        total = float(sum(solution.energy.values()))
        reports.append(StageReport(rate, len(t_stage), solution.status, solution.iterations, total,
                                   time.perf_counter() - built, solution.remaining))
        say(f"stage {k + 1}: {rate:g} Hz, {len(t_stage)} frames, {solution.iterations} iterations, "
            f"energy {total:.6g} ({solution.decrement} Newton decrement {solution.remaining:.3g}), "
            f"{solution.status}"
            f"{'' if solution.success else ' (not converged)'}, {time.perf_counter() - built:.1f} s")
    t_end = extended_times(t_prev, options.end_frames, reports[-1].rate_hz)
    return trim(assemble_result(stage, solution, t_end, motion, reports, failures), options.end_frames)


def _solve(stage: Stage, q, theta, p, lower, upper) -> StageSolution:
    """One stage's IPOPT solve; a numerical exception inside it is a failed stage."""
    try:
        return stage.solve(q, theta, p, lower, upper)
    except RuntimeError as exc:
        x = stage.pack(q, theta)
        energy = stage.terms(x, p)
        return StageSolution(q, theta, energy, False, f"error: {str(exc).splitlines()[0]}", 0, 0.0, math.nan)


def _tilt_deg(theta: np.ndarray, up: np.ndarray) -> float:
    normal = environment(theta, up)[0]
    return math.degrees(math.acos(float(np.clip(normal @ (up / np.linalg.norm(up)), -1, 1))))
