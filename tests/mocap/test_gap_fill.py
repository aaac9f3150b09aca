"""Whole-foot gaps filled from the other leg (problems.mocap.gap_fill) and the kinematic fit's
pose targets it uses (problems.mocap.kinematic_fit.fit_motion(targets=...)).

The synthetic gait is exactly symmetric: every left-leg angle is the right's half a stride later
(the hips mirrored in the sagittal plane), so the other leg at the found lag IS the missing leg
and the targets must equal the truth to rounding."""

import numpy as np
import pytest

from dynamics.body3d import Body3D, BodyParams
from dynamics.quaternion import product
from problems.mocap import gap_fill
from problems.mocap.kinematic_fit import fit_motion
from problems.mocap.motion import JOINT_NAMES, Motion, Subject

FPS, T, STRIDE = 30.0, 60, 30
SUBJECT = Subject(mass_kg=70.0, height_m=1.75, sex="male")
LENGTHS = {
    "thigh": 0.43, "shank": 0.41, "upper_arm": 0.30, "forearm": 0.27, "hip_width": 0.18,
    "shoulder_width": 0.36, "shoulder_drop": 0.05, "ankle_height": 0.07, "foot": 0.26,
    "lower_trunk": 0.12, "mid_trunk": 0.19, "upper_trunk": 0.21, "head_neck": 0.24,
}  # fmt: skip


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(n, 4) unit quaternions (w, x, y, z) of rotations by ``angle`` (n,) about ``axis``."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([np.cos(angle / 2)[:, None], np.sin(angle / 2)[:, None] * axis], axis=1)


def symmetric_gait(body: Body3D) -> np.ndarray:
    """(T, n_q): a walking-like sequence, stride STRIDE frames; the right leg's hip (flexion about
    y with a little abduction about x and twist about z), knee and ankle hinges are smooth
    periodic curves, the left leg's the same STRIDE / 2 frames later, its hip mirrored."""
    c = body.coordinates
    t = np.arange(-STRIDE, T + STRIDE)
    phase = 2 * np.pi * t / STRIDE
    q = np.tile(body.reference_q(), (len(t), 1))
    q[:, 0] = 1.2 * t / FPS
    q[:, 2] = 0.95 + 0.02 * np.cos(2 * phase)
    legs = {"knee": 0.6 + 0.5 * np.sin(phase) + 0.1 * np.sin(2 * phase),
            "ankle_flex": 0.2 * np.cos(phase + 0.4), "ankle_pron": 0.05 * np.sin(phase + 1.0)}
    flexion, abduction, twist = 0.4 * np.sin(phase - 0.7), 0.05 * np.cos(phase), 0.15 * np.sin(phase + 0.3)
    hip = product(product(_axis_angle([0, 1, 0], flexion), _axis_angle([1, 0, 0], abduction)),
                  _axis_angle([0, 0, 1], twist))
    for h, values in legs.items():
        q[:, c.q_index(f"r_{h}")] = values[:, None]
        q[:, c.q_index(f"l_{h}")] = np.roll(values, STRIDE // 2)[:, None]
    q[:, c.q_index("r_hip")] = hip
    q[:, c.q_index("l_hip")] = np.roll(hip, STRIDE // 2, axis=0) * gap_fill.MIRROR
    return q[STRIDE : STRIDE + T]


@pytest.fixture(scope="module")
def gait():
    body = Body3D(BodyParams(SUBJECT.height_m, SUBJECT.mass_kg, SUBJECT.sex, lengths=LENGTHS))
    return body, symmetric_gait(body)


def left_foot_gap(first: int, stop: int) -> np.ndarray:
    """(T, J) weights: everything observed but the left ankle/heel/toe/mtp in frames first..stop-1."""
    w = np.ones((T, len(JOINT_NAMES)))
    for j in gap_fill.FOOT_JOINTS:
        w[first:stop, JOINT_NAMES.index(f"l_{j}")] = 0.0
    return w


def test_the_other_leg_at_the_found_lag_is_the_missing_leg(gait):
    body, q = gait
    u, target, filled = gap_fill.gap_targets(body, q, JOINT_NAMES, left_foot_gap(30, 45), FPS)
    assert len(filled) == 1
    g = filled[0]
    assert (g.side, g.first, g.stop) == ("l", 30, 45) and abs(g.lag) == STRIDE // 2 and g.correlation > 0.999
    cols = gap_fill.hinge_columns(body, "l")
    hip = body.coordinates.q_index("l_hip")
    np.testing.assert_allclose(target[30:45, cols], q[30:45, cols], atol=1e-12)
    np.testing.assert_allclose(target[30:45, hip], q[30:45, hip], atol=1e-12)
    assert np.all(u[30:45, cols] == 1.0) and np.all(u[30:45, hip] == gap_fill.HIP_TARGET)
    assert np.count_nonzero(u) == 15 * 7  # three hinges and one quaternion in 15 frames, nothing else
    np.testing.assert_array_equal(np.delete(target, np.s_[30:45], axis=0), np.delete(q, np.s_[30:45], axis=0))


def test_gaps_it_leaves_alone(gait):
    body, q = gait
    for first, stop in ((55, 60), (0, 12), (20, 22)):  # at the clip's end, at its start, 2 frames (< 0.1 s)
        assert gap_fill.gap_targets(body, q, JOINT_NAMES, left_foot_gap(first, stop), FPS)[2] == []
    unrelated = q.copy()
    knee = body.coordinates.q_index("r_knee")
    unrelated[:, knee] = np.random.default_rng(3).normal(0.6, 0.3, (T, 1))  # knees that do not correlate
    assert gap_fill.gap_targets(body, unrelated, JOINT_NAMES, left_foot_gap(30, 45), FPS)[2] == []


@pytest.mark.slow
def test_fit_targets_hold_what_the_data_do_not_see(gait):
    """A whole-foot gap over the left swing: the plain fit interpolates the knee from the gap's
    edges; with the other leg's angles as targets the refit recovers the true left foot."""
    body, q = gait
    P = np.asarray(body.landmarks.map(T)(q.T)).reshape(3, -1, T, order="F").transpose(2, 1, 0)
    w = left_foot_gap(30, 45)
    motion = Motion(FPS, (0.0, 0.0, 1.0), "synthetic", JOINT_NAMES,
                    np.where(w[:, :, None] > 0, P, np.nan), subject=SUBJECT)
    fit = fit_motion(motion, LENGTHS)
    refit, filled = gap_fill.fill_gaps(motion, fit, 0.01)
    assert len(filled) == 1
    feet = [JOINT_NAMES.index(f"l_{j}") for j in gap_fill.FOOT_JOINTS]
    before = np.linalg.norm(fit.landmarks()[30:45][:, feet] - P[30:45][:, feet], axis=2).max()
    after = np.linalg.norm(refit.landmarks()[30:45][:, feet] - P[30:45][:, feet], axis=2).max()
    print(f"\nleft foot in the gap, largest error: fit {1000 * before:.1f} mm, gap-filled refit {1000 * after:.2f} mm; "
          f"observed RMS {1000 * fit.rms:.3f} -> {1000 * refit.rms:.3f} mm")
    assert before > 0.05 and after < 0.005
    assert refit.rms < 1e-3
