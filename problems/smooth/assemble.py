"""The smoother's result from its last stage's solution (:func:`assemble_result`), kept apart
from :mod:`problems.smooth.smoother`'s procedure."""

from __future__ import annotations

import numpy as np

from dynamics.gravity import STANDARD_GRAVITY
from problems.mocap.motion import JOINT_NAMES, Motion
from problems.smooth.energy import environment
from problems.smooth.plausibility import ground_contact_failure
from problems.smooth.result import SmoothResult, StageReport
from problems.smooth.root import root_wrench
from problems.smooth.stage import Stage, StageSolution

COP_MIN_FRACTION = 0.02
"""A foot's centre of pressure is reported where it carries at least 2 % of body weight."""


def assemble_result(stage: Stage, solution: StageSolution, t: np.ndarray, motion: Motion,
                    reports: list[StageReport], failures: list[str]) -> SmoothResult:
    """The :class:`SmoothResult` of the last stage's ``solution`` at the stage times ``t`` (s):
    joints and poses, ground, gravity and contact constants, per-foot GRF (N, world frame) and
    COP on the plane (m; NaN below ``COP_MIN_FRACTION`` of body weight), joint torques and root
    wrench (NaN on the last two frames: forward differences), the energy, and the status:
    "failed" with the reasons where ``failures`` is not empty or the feet never reach the
    ground (:func:`problems.smooth.plausibility.ground_contact_failure`)."""
    body, T = stage.body, stage.T
    q = body.normalize_q(solution.q)
    theta = solution.theta
    up = np.asarray(motion.up, float)
    normal, offset, gravity, kn, gn, g_tan = environment(theta, up)
    P = np.asarray(body.landmarks.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    joints = P[:, [body.landmark_names.index(n) for n in JOINT_NAMES]]
    Q = q.T
    _, _, tau, _, _, fc = (np.asarray(v) for v in stage.fns.dynamics.map(T - 2)(Q[:, :-2], Q[:, 1:-1], Q[:, 2:], theta))
    n_c = len(body.contact_point_names)
    rf, rt = root_wrench(body, q, stage.rate_hz, fc, gravity)
    nan = lambda k: np.full((T, k), np.nan)  # noqa: E731
    torques, root_force, root_torque = nan(len(body.joint_torque_names)), nan(3), nan(3)
    torques[:-2], root_force[:-2], root_torque[:-2] = tau.T, rf.T, rt.T
    forces = fc.reshape(3, T - 2, n_c).transpose(1, 2, 0)                 # (T-2, Nc, 3)
    C = np.asarray(body.contact_points.map(T)(Q)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    segs = np.array(body.contact_point_segments)
    grf, cop = {}, {}
    weight = body.total_mass * STANDARD_GRAVITY
    for side, prefix in (("left", "l_"), ("right", "r_")):
        idx = np.flatnonzero(np.char.startswith(segs, prefix))
        f = forces[:, idx]
        g, c = nan(3), nan(3)
        g[:-2] = f.sum(axis=1)
        fn = np.clip(f @ normal, 0.0, None)                                 # (T-2, k)
        total = fn.sum(axis=1)
        ok = total >= COP_MIN_FRACTION * weight
        point = np.einsum("tk,tki->ti", fn, C[:-2, idx]) / np.where(ok, total, 1.0)[:, None]
        point = point - ((point @ normal) - offset)[:, None] * normal      # onto the plane
        c[:-2] = np.where(ok[:, None], point, np.nan)
        grf[side], cop[side] = g, c
    floating = ground_contact_failure(C @ normal - offset)
    failures = failures + ([floating] if floating else [])
    status = "solved" if not failures else "failed"
    reason = "" if not failures else "; ".join(failures)
    return SmoothResult(
        fps=float(stage.rate_hz), t=np.asarray(t, float), joint_names=JOINT_NAMES, joints=joints,
        q=q, q_names=body.q_names, ground_normal=np.asarray(normal, float), ground_offset=float(offset),
        gravity_direction=np.asarray(gravity, float) / np.linalg.norm(gravity),
        contact={"kn": float(kn), "gn": float(gn), "g_tan": float(g_tan)}, grf=grf, cop=cop,
        joint_torques=torques, torque_names=body.joint_torque_names, root_force=root_force,
        root_torque=root_torque, energy=dict(solution.energy), status=status, reason=reason,
        iterations=int(sum(r.iterations for r in reports)), mass_kg=float(body.total_mass),
        stages=tuple(reports))
