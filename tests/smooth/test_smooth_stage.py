"""Stage start and stop: the cubic-spline interpolation between stages (against slerp) and
the converged-stage stop by the exact Newton decrement's certificate (issue 12 items 1, 6, 7)."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from dynamics.body3d import Body3D
from dynamics.body3d.params import BodyParams
from problems.smooth.resample import resample_poses
from problems.smooth.stage import Stage
from problems.smooth.stage_monitor import CONVERGED
from problems.smooth.weights import Weights

UP = np.array([0.0, 0.0, 1.0])


def _rotation_track(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(angle (rad), quaternion (T, 4) w-first) of a rotation about a fixed axis whose
    angle is a smooth function of time t (s)."""
    angle = 0.8 * np.sin(2 * math.pi * 0.9 * t) + 0.3 * t
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    return angle, np.column_stack([np.cos(angle / 2), np.sin(angle / 2)[:, None] * axis])


def _angle(q: np.ndarray) -> np.ndarray:
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    return 2 * np.arctan2(q[:, 1:] @ axis, q[:, 0])


def test_cubic_resampling_is_exact_on_a_cubic_coordinate():
    t_src, t_dst = np.arange(9) / 30.0, np.arange(17) / 60.0
    x = lambda t: 0.3 - 1.2 * t + 4.0 * t**2 - 7.0 * t**3  # noqa: E731
    out = resample_poses(x(t_src)[:, None], t_src, t_dst, ())
    assert out[:, 0] == pytest.approx(x(t_dst), abs=1e-13)


def test_cubic_resampling_keeps_the_accelerations_that_slerp_zigzags():
    """30 Hz -> 60 Hz of a smooth rotation: the second differences of the angle at 60 Hz
    (the stage's accelerations) against the true ones: slerp puts twice the 30 Hz value on
    every source frame and zero between them, the spline follows the motion."""
    t_src, t_dst = np.arange(31) / 30.0, np.arange(61) / 60.0
    _, q = _rotation_track(t_src)
    true = np.diff(_rotation_track(t_dst)[0], 2) * 60.0**2
    errors = {}
    for method in ("slerp", "cubic"):
        out = resample_poses(np.column_stack([t_src, q]), t_src, t_dst, (1,), method=method)
        assert np.linalg.norm(out[:, 1:], axis=1) == pytest.approx(np.ones(len(t_dst)))
        assert out[:, 0] == pytest.approx(t_dst)
        errors[method] = np.abs(np.diff(_angle(out[:, 1:]), 2) * 60.0**2 - true)[2:-2].max()
    scale = np.abs(true).max()                                   # 26 rad/s^2
    assert errors["slerp"] > 0.5 * scale
    assert errors["cubic"] < 0.05 * scale
    assert errors["cubic"] < 0.02 * errors["slerp"]


def test_cubic_resampling_ignores_quaternion_signs():
    t_src, t_dst = np.arange(12) / 30.0, np.arange(23) / 60.0
    _, q = _rotation_track(t_src)
    flipped = q * np.where(np.arange(len(q)) % 3 == 1, -1.0, 1.0)[:, None]
    a = resample_poses(q, t_src, t_dst, (0,))
    b = resample_poses(flipped, t_src, t_dst, (0,))
    assert np.abs(np.sum(a * b, axis=1)) == pytest.approx(np.ones(len(t_dst)), abs=1e-12)
    assert _angle(a) == pytest.approx(_rotation_track(t_dst)[0], abs=2e-4)


def test_short_sources_fall_back_to_slerp_and_bad_methods_are_refused():
    t_src, t_dst = np.arange(3) / 30.0, np.arange(5) / 60.0
    _, q = _rotation_track(t_src)
    assert resample_poses(q, t_src, t_dst, (0,)) == pytest.approx(resample_poses(q, t_src, t_dst, (0,), "slerp"))
    with pytest.raises(ValueError, match="method"):
        resample_poses(q, t_src, t_dst, (0,), "linear")


@pytest.mark.slow
def test_a_converged_stage_stops_on_the_certificate():
    """A body standing still, observed at its own landmarks, from a perturbed start, with
    the dynamics terms' deviations 1000x Table 6.1's (the contact-gated torques make the
    real energy converge slowly, module docstring of the stage; this test is about the
    stop): IPOPT's first-order test (tol 1e-8) is not met; the monitor stops the stage at
    the first iterate whose Gauss-Newton decrement is within the tolerance where the exact
    Newton decrement certifies a minimum (the exact Hessian positive definite there, checked
    here by a dense eigensolve, and g^T H^-1 g / 2 within the tolerance), and says so. A stage
    whose Gauss-Newton run is capped at 2 iterations reaches the certificate by its polish run."""
    body = Body3D(BodyParams(1.7, 70.0, "male"))
    names = ("pelvis", "l_knee", "r_knee", "l_ankle", "r_ankle", "l_toe", "r_toe", "neck")
    T = 6
    w = Weights()
    loose = replace(w, sigma_rf=1e3 * w.sigma_rf, sigma_rtau=1e3 * w.sigma_rtau,
                    sigma_dtau={k: 1e3 * v for k, v in w.sigma_dtau.items()})
    # polish "projected" as written (Stage's default until 90d5632 made it None, as SmoothOptions'):
    # without it this stage stops on its Gauss-Newton decrement at 19 iterations, the exact
    # decrement 1.6e-4 > 1e-4 there, and reports Gauss_Newton_Decrement_Not_Certified
    stage = Stage(body, names, UP, T, 30.0, loose, contact_segments=("l_foot", "r_foot"), max_iterations=60,
                  polish="projected")
    q = np.tile(body.reference_q(), (T, 1))
    landmarks = np.asarray(body.landmarks(q[0])).T
    soles = np.asarray(body.contact_points(q[0])).T
    segments = np.array(body.contact_point_segments)
    offset = soles[np.isin(segments, ("l_foot", "r_foot")), 2].min()
    y = np.tile(landmarks[[body.landmark_names.index(n) for n in names]], (T, 1, 1))
    p = stage.parameters(y, np.ones((T, len(names))), q)
    theta = np.array([0.0, 0.0, offset, 0.0, 0.0, math.log(10.0), math.log(2.0), math.log(2.0)])
    lower = np.r_[-0.5, -0.5, offset - 0.25, -0.5, -0.5, theta[5:]]
    upper = np.r_[0.5, 0.5, offset + 0.25, 0.5, 0.5, theta[5:]]
    start = q + 0.01 * np.random.default_rng(0).standard_normal(q.shape)
    sol = stage.solve(start, theta, p, lower, upper)
    energy = sum(sol.energy.values())
    assert sol.status == CONVERGED and sol.success, (sol.status, sol.iterations, sol.remaining, energy)
    assert sol.remaining <= stage.tolerance * max(1.0, energy)
    x = stage.pack(sol.q, sol.theta)
    lbx, ubx = stage.bounds(lower, upper)
    _, g = stage.value_and_gradient(x, p)
    free = np.flatnonzero(lbx < ubx)
    upper_h = np.asarray(ca.DM(stage.assembly.sparsity, stage.hessian_nonzeros(x, p, exact=True)).full())
    H = (upper_h + np.triu(upper_h, 1).T)[np.ix_(free, free)]
    assert np.linalg.eigvalsh(H).min() > 0
    H += np.eye(len(free)) * 1e-12 * np.abs(np.diag(H)).max()      # remaining_decrease's shift
    assert sol.remaining == pytest.approx(0.5 * g[free] @ np.linalg.solve(H, g[free]), rel=1e-6)
    # the second run: Gauss-Newton capped at 2 iterations, then the polish run (exact Hessian)
    # goes on from there to the certificate
    polished = Stage(body, names, UP, T, 30.0, loose, contact_segments=("l_foot", "r_foot"), max_iterations=2,
                     polish="exact", polish_iterations=58)
    polished._dyn_h = stage._dyn_h       # the same energy: its exact blocks (8 s CPU to build) shared
    again = polished.solve(start, theta, p, lower, upper)
    assert again.status == CONVERGED and again.success and 2 < again.iterations < 60, (again.status, again.iterations)
    assert again.remaining <= stage.tolerance * max(1.0, sum(again.energy.values()))
    assert sol.iterations < 60
    # the same with the modified Newton polish (problems.smooth.polish) as the second phase
    newton = Stage(body, names, UP, T, 30.0, loose, contact_segments=("l_foot", "r_foot"), max_iterations=2,
                   polish="newton", polish_iterations=58)
    newton._dyn_h = stage._dyn_h
    third = newton.solve(start, theta, p, lower, upper)
    assert third.status == CONVERGED and third.success and 2 < third.iterations < 60, (third.status, third.iterations)
    assert third.remaining <= stage.tolerance * max(1.0, sum(third.energy.values()))


@pytest.mark.slow
def test_the_result_status_follows_the_last_stage(monkeypatch):
    """The result is not failed for an earlier stage that did not converge (it only starts
    the next) when the last stage is certified. The stages' solves are stand-ins (the verdict
    each returns is the test's input); only the last stage is built with the certificate."""
    from pathlib import Path

    from problems.mocap.motion import Motion
    from problems.mocap.motion_file import read_motion
    from problems.smooth import smoother
    from problems.smooth.stage import StageSolution

    m = read_motion(Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5")
    motion = Motion(m.fps, m.up, m.source, m.names, np.array(m.positions[:6]), subject=m.subject)
    built: list[bool] = []

    def run(verdicts):
        calls = iter(verdicts)

        def solve(stage, q, theta, p, lower, upper):
            built.append(stage.certify)
            ok = next(calls)
            return StageSolution(q, theta, stage.terms(stage.pack(q, theta), p), ok, "stand-in", 1, 0.0,
                                 0.0 if ok else 5.0, "exact" if stage.certify else "gauss-newton")

        monkeypatch.setattr(smoother, "_solve", solve)
        return smoother.smooth_motion(motion, smoother.SmoothOptions(rate_hz=60.0, threads=1, continuation_zeta=None))

    result = run([False, True])
    assert [s.rate_hz for s in result.stages] == [30.0, 60.0] and built == [False, True]
    assert "stage" not in result.reason, result.reason
