"""Ground plane, contact forces, joint torques and root forces from motion alone.

``python -m problems.contact in.h5 --out out.h5 [--plots DIR]``: reads a motion file
(FORMATS.md), fits the 12-part body to it (``problems.kinematic_fit``), and estimates the
ground plane and the contact law (kN, dN, dT) by minimising the summed squared root
wrench, thesis (5.10), with IPOPT and exact derivatives (``--solver lbfgsb``: the
thesis's L-BFGS-B on the same objective), with Laplace standard deviations and a fall-back
on the file's up when the clip does not determine the plane. Writes the per-foot ground
reaction forces and centres of pressure (forces that supply the motion's root wrench at
every frame, spread over the points in contact), per segment group, the forces at every
contact point, the joint torques and the root force with and without contact.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import h5py
import numpy as np

from dynamics.contact import ContactLaw
from dynamics.gravity import STANDARD_GRAVITY
from ocp.differences import ALIGNMENTS
from problems.common.atomic import atomic_path
from problems.common.cli import FAILED, Parser, fail
from problems.common.hdf5 import string_array, write_group
from problems.contact.fit import SOLVERS, Estimate, explained_fraction
from problems.contact.forces import Forces, forces
from problems.contact.kinematics import Kinematics, contact_data, kinematics
from problems.contact.objective import THETA_NAMES
from problems.contact.rest_ground import rest_lengths, rest_normal, tilt_from
from problems.contact.uncertainty import TILT_STD_MAX_DEG, Uncertainty, estimate_with_uncertainty
from problems.mocap.glitches import pose_jump_frames
from problems.mocap.motion import Motion, MotionError
from problems.mocap.motion_file import read_motion
from problems.mocap.plausibility import check_motion, fit_problem

FORMAT = "contact"
VERSION = 1
SMOOTHING_HZ = 6.0
"""Half-power frequency (Hz) of the pose smoothing before the dynamics: the cut-off
biomechanics uses for walking kinematics before inverse dynamics (Winter, Biomechanics and
Motor Control of Human Movement, 4th ed., 2009, section 2.2.4.4), well above the step
frequency (~2 Hz) and its first harmonics, below the differencing noise of 30-120 Hz
recordings. (Pose tracking keeps ``problems.kinematic_fit``'s 16 Hz.)"""


IMPULSE = False
"""Whether the law's fit is constrained to the impulse-momentum balance by default. Off:
the reported forces (``problems.contact.distribution``, its ``IMPULSE``) meet the balance
of the whole clip by construction, and constraining the law's own mean as well costs the
run 4.6 points of explained fraction (59.6 -> 55.0 %) and the jump 2.4 (40.9 -> 38.5 %),
with the walks within 0.1 point; without the fall-back on ``up`` it tilted the jump's
plane to 11.8 deg (``--impulse`` of ``python -m problems.contact_validation``;
results/README.md)."""


@dataclass(frozen=True)
class ContactResult:
    """One estimation: the fitted motion, the estimate and the forces it implies."""

    motion: Motion
    fit: object  # problems.mocap.kinematic_fit.PoseFit
    kinematics: Kinematics
    estimate: Estimate
    forces: Forces
    explained_fraction: float
    excluded: np.ndarray  # (T',) bool: output frames left out of the estimation (pose jumps)
    smoothing_hz: float  # half-power frequency of the pose smoothing
    uncertainty: Uncertainty  # Laplace standard deviations; whether the plane came from the prior
    implausible: str = ""  # why the result cannot be trusted (problems.mocap.plausibility.fit_problem), or ""
    feet_rest_normal: np.ndarray | None = None  # the plane the feet's rest geometry was refitted against (rest_ground), or None (up)

    @property
    def status(self) -> str:
        return "solved" if self.estimate.success and not self.implausible else "failed"


def run(motion: Motion, solver: str = "ipopt", alignment: str = "centred", progress: bool = True,
        law: ContactLaw = ContactLaw(), exclude_jumps: bool = True, smoothing_hz: float = SMOOTHING_HZ,
        impulse: bool | None = None) -> ContactResult:
    """Fit (poses smoothed at ``smoothing_hz``), estimate and evaluate; ``progress``
    prints the stages to stderr.

    With ``exclude_jumps`` the frames where the whole recorded pose jumps
    (``problems.mocap.glitches``) are left out of the estimate and of the explained fraction
    (their forces are still reported). With ``impulse`` (IPOPT only) the law's forces meet
    the impulse-momentum balance of the frames used (``problems.contact.fit``). The Laplace
    standard deviations follow; if they leave the plane's tilt undetermined
    (``problems.contact.uncertainty``) the estimate is repeated with a prior on the tilt,
    and if the resting support points span a plane the body is fitted again with the
    feet's rest geometry measured against it and the plane estimated again
    (``problems.contact.rest_ground``)."""
    from problems.mocap.kinematic_fit import fit_motion

    def say(text: str) -> None:
        if progress:
            print(text, file=sys.stderr, flush=True)

    start = time.perf_counter()
    say(f"fitting the body to {motion.positions.shape[0]} frames x {len(motion.names)} joints ...")
    fit = fit_motion(motion, smoothness=smoothness_for(smoothing_hz), progress=progress)
    say(f"  fit RMS {1000 * fit.rms:.1f} mm ({time.perf_counter() - start:.1f} s)")
    impulse = (IMPULSE if impulse is None else impulse) and solver == "ipopt"
    kin, data, jumps, used, est, spread = _estimate(motion, fit, solver, alignment, law, impulse, exclude_jumps, say)
    normal = rest_normal(spread)
    if normal is not None:
        say(f"refitting with the feet's rest geometry measured against the plane of the resting support points "
            f"({tilt_from(normal, motion.up):.2f} deg from up; problems.contact.rest_ground) ...")
        fit = fit_motion(motion, rest_lengths(motion, normal), smoothness=smoothness_for(smoothing_hz),
                         guess=fit.q, progress=progress)
        say(f"  fit RMS {1000 * fit.rms:.1f} mm ({time.perf_counter() - start:.1f} s)")
        kin, data, jumps, used, est, spread = _estimate(motion, fit, solver, alignment, law, impulse, exclude_jumps, say)
    result_forces = forces(fit.body, kin, data, est.environment, law, untrusted=jumps)
    return ContactResult(motion, fit, kin, est, result_forces, explained_fraction(used, est.theta), jumps, smoothing_hz,
                         spread, fit_problem(fit.rms) or "", normal)


def _estimate(motion: Motion, fit, solver: str, alignment: str, law: ContactLaw, impulse: bool,
              exclude_jumps: bool, say) -> tuple:
    """Kinematics, contact data, the frames in pose jumps, the data used, the estimate and
    its uncertainty for one fit of the body (``run``)."""
    kin = kinematics(fit.body, fit.q, motion.fps, alignment)
    data = contact_data(fit.body, kin, motion.up)
    jumps = pose_jump_frames(motion.positions, motion.fps)[kin.frames] if exclude_jumps else np.zeros(len(kin.frames), bool)
    if jumps.any():
        say(f"  leaving out {jumps.sum()} frames inside pose jumps of the recording: {kin.frames[jumps].tolist()}")
    used = data.frames(~jumps)
    say(f"estimating plane and contact law over {used.n_frames} frames, {data.n_points} contact points "
        f"near the ground ({solver}) ...")
    est, spread = estimate_with_uncertainty(used, solver, law, impulse)
    say(f"  {est.status}, {est.iterations} iterations, {est.wall_time:.2f} s")
    if spread.plane_prior:
        say(f"  the law's fit does not determine the plane (tilt std {spread.free_tilt_std_deg:.2f} > {TILT_STD_MAX_DEG:g} deg): "
            f"estimated with the prior {_prior_text(spread)}")
    return kin, data, jumps, used, est, spread


def smoothness_for(hz: float) -> float:
    """The kinematic fit's smoothing time constant (s) for a half-power frequency (Hz)."""
    if not (math.isfinite(hz) and hz > 0):
        raise ValueError(f"smoothing frequency must be a positive number of Hz, got {hz}")
    return 1.0 / (2.0 * math.pi * hz)


def write_result(path: Path, result: ContactResult, source: str) -> None:
    """``out.h5`` (layout in the README), written atomically."""
    est, f, body = result.estimate, result.forces, result.fit.body
    env = est.environment
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        write_group(h5, "/", attrs=dict(
            format=FORMAT, version=VERSION, status=result.status, source=source,
            explained_fraction=result.explained_fraction, solver=est.solver, solver_status=est.status,
            iterations=est.iterations, wall_time_s=est.wall_time, objective=est.objective,
            fit_rms_m=result.fit.rms, mass_kg=body.total_mass, fps=result.motion.fps,
            excluded_frames=int(result.excluded.sum()), smoothing_hz=result.smoothing_hz,
            feet_rest_normal=result.motion.up if result.feet_rest_normal is None else result.feet_rest_normal,
            feet_refitted=result.feet_rest_normal is not None,
            status_reason=result.implausible or ("" if est.success else f"{est.solver}: {est.status}")))
        write_group(h5, "ground", attrs=dict(normal=env.normal, offset=env.offset))
        write_group(h5, "contact", attrs=dict(kN=env.kN, dN=env.dN, dT=env.dT, impulse_constraint=est.impulse))
        spread = result.uncertainty
        write_group(h5, "uncertainty", attrs=dict(
            **{f"{name}_std": value for name, value in zip(THETA_NAMES, spread.std)},
            tilt_std_deg=spread.tilt_std_deg, residual_variance=spread.residual_variance,
            residual_autocorrelation=spread.residual_autocorrelation, correlation_factor=spread.correlation_factor,
            plane_prior=spread.plane_prior, plane_prior_std_deg=spread.prior_std_deg, free_tilt_std_deg=spread.free_tilt_std_deg,
            plane_prior_centre=spread.prior_centre, plane_prior_reason=spread.prior_reason,
            at_bound=string_array([n for n, b in zip(THETA_NAMES, spread.at_bound) if b])))
        write_group(h5, "/", datasets={
            "t": result.kinematics.t, "frames": result.kinematics.frames, "excluded": result.excluded,
            **{f"grf/{side}/{key}": getattr(f, f"foot_{key}")[side]
               for side in ("left", "right") for key in ("force", "cop")},
            "root_force": f.root_force, "root_torque": f.root_torque,
            "root_force_no_contact": f.root_force_no_contact, "root_torque_no_contact": f.root_torque_no_contact,
            "joint_torques": f.joint_torques, "joint_names": string_array(body.joint_torque_names),
            "contact_forces": f.contact, "contact_point_names": string_array(body.contact_point_names),
            "law/contact_forces": f.law_contact,
            **{f"law/grf/{side}/force": f.law_foot_force[side] for side in ("left", "right")},
            **{f"groups/{name}/force": force for name, force in f.group_force.items()},
            "q": result.kinematics.q, "q_names": string_array(body.q_names)})
        write_group(h5, "fit", attrs=dict(result.fit.joint_rms))


def summary(result: ContactResult) -> str:
    est, f = result.estimate, result.forces
    env = est.environment
    weight = result.fit.body.total_mass * STANDARD_GRAVITY
    vertical = sum(f.foot_force[s] for s in ("left", "right")) @ env.normal
    lines = [
        f"status        {result.status} ({est.solver}: {est.status}, {est.iterations} iterations, {est.wall_time:.2f} s)"
        + (f": {result.implausible}" if result.implausible else ""),
        f"ground        normal ({env.normal[0]:+.4f}, {env.normal[1]:+.4f}, {env.normal[2]:+.4f}), offset {env.offset:+.4f} m",
        f"contact law   kN {env.kN:.3f}, dN {env.dN:.3f}, dT {env.dT:.3f}",
        "std (Laplace) " + ", ".join(f"{name} {_std_text(name, s, b)}" for name, s, b in
                                     zip(THETA_NAMES, result.uncertainty.std, result.uncertainty.at_bound))
        + (f"; plane undetermined by the law's fit: prior {_prior_text(result.uncertainty)}" if result.uncertainty.plane_prior else ""),
        f"explained     {100 * result.explained_fraction:.1f} % of the root force"
        + (f" ({result.excluded.sum()} frames in pose jumps left out)" if result.excluded.any() else ""),
        f"mean GRF      {vertical.mean():.1f} N normal to the ground ({vertical.mean() / weight:.3f} body weights)",
        f"fit           RMS {1000 * result.fit.rms:.1f} mm"
        + ("" if result.feet_rest_normal is None else
           f"; feet's rest geometry measured against the resting support points' plane "
           f"({tilt_from(result.feet_rest_normal, result.motion.up):.2f} deg from up)"),
    ]
    return "\n".join(lines)


def _prior_text(spread: Uncertainty) -> str:
    if spread.prior_centre == "support":
        return f"on the plane of the resting support points +- {spread.prior_std_deg:.2f} deg"
    why = ("the resting support points are level within their systematic error" if spread.prior_reason == "level"
           else "too few resting contact frames to tell the ground's tilt")
    return f"up +- {spread.prior_std_deg:g} deg ({why})"


def _std_text(name: str, std: float, at_bound: bool) -> str:
    if not math.isfinite(std):
        return "at bound" if at_bound else "undetermined"
    return f"{math.degrees(std):.3f} deg" if name.startswith("tilt") else (f"{100 * std:.2f} cm" if name == "offset" else f"{std:.3f}")


def parser() -> Parser:
    p = Parser(prog="python -m problems.contact", description=__doc__.split("\n\n")[1].replace("``", ""),
               epilog="example: python -m problems.contact ../shared/data/opensim_gait2354_walk.h5 "
                      "--out out/contact.h5 --plots out/contact")
    p.add_argument("motion", type=Path, help="motion file (HDF5, FORMATS.md)")
    p.add_argument("--out", type=Path, required=True, help="output file (HDF5)")
    p.add_argument("--plots", type=Path, help="directory for the figures (GRF, torques, root force, strip)")
    p.add_argument("--solver", choices=SOLVERS, default="ipopt",
                   help="ipopt (exact derivatives, default) or lbfgsb (the thesis's optimiser)")
    p.add_argument("--alignment", choices=ALIGNMENTS, default="centred",
                   help="pairing of differenced accelerations with the model: centred (default, second "
                        "order) or euler (as the thesis; biases the damping)")
    p.add_argument("--keep-jumps", action="store_true",
                   help="use every frame, also those where the whole recorded pose jumps (by default they "
                        "are left out of the estimate: no force explains them)")
    p.add_argument("--smoothing-hz", type=float, default=SMOOTHING_HZ, metavar="HZ",
                   help=f"half-power frequency of the pose smoothing before differencing (default {SMOOTHING_HZ:g} Hz, "
                        "the biomechanics convention for gait)")
    p.add_argument("--impulse", action="store_true",
                   help="constrain the law's mean vertical force to the clip's impulse-momentum balance "
                        "(m g + m (v_end - v_start) / duration; ipopt only); the reported forces meet it anyway")
    p.add_argument("--quiet", action="store_true", help="no progress messages")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if not (math.isfinite(args.smoothing_hz) and args.smoothing_hz > 0):
        fail(f"--smoothing-hz must be a positive number of Hz, got {args.smoothing_hz}")
    if args.impulse and args.solver != "ipopt":
        fail("--impulse needs --solver ipopt (L-BFGS-B handles bounds only, no constraints)")
    if args.out.exists() and args.out.is_dir():
        fail(f"--out {args.out} is a directory; give a file name, e.g. {args.out / 'contact.h5'}")
    try:
        motion = read_motion(args.motion)
        check_motion(motion, "contact", args.motion)
    except MotionError as exc:
        fail(str(exc))
    try:
        result = run(motion, args.solver, args.alignment, progress=not args.quiet, exclude_jumps=not args.keep_jumps,
                     smoothing_hz=args.smoothing_hz, impulse=args.impulse)
    except ValueError as exc:
        fail(f"{args.motion}: {exc}")
    write_result(args.out, result, str(args.motion))
    if args.plots:
        from problems.contact.plots import write_plots

        write_plots(args.plots, result)
    print(summary(result))
    print(f"wrote {args.out}" + (f" and figures in {args.plots}" if args.plots else ""))
    return 0 if result.status == "solved" else FAILED


if __name__ == "__main__":
    sys.exit(main())
