"""Each metric on a hand-built case whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.smooth.metrics import (FOOT_POINTS, Output, accel_error_mm, angle_deg, clean_contact, float_mm,
                                     foot_skate_mm, grf_scores, ground_offset_error_mm, mpjpe_mm, penetration_mm,
                                     root_force_rms_pct, sample, score)

FLAT = (np.array([0.0, 0.0, 1.0]), 0.0)


def test_sample_is_exact_on_a_multiple_and_linear_otherwise():
    values = np.arange(121, dtype=float)[:, None] * np.array([1.0, -2.0])     # frame index at 120 Hz
    t = np.arange(31) / 30.0
    np.testing.assert_array_equal(sample(values, 120.0, t)[:, 0], 4.0 * np.arange(31))
    line = 0.7 + 3.0 * np.arange(51) / 50.0                                    # 50 Hz, 1 s
    np.testing.assert_allclose(sample(line, 50.0, t), 0.7 + 3.0 * t, atol=1e-12)
    with pytest.raises(ValueError):
        sample(line, 50.0, np.array([1.1]))


def test_mpjpe_of_a_constant_offset_and_accel_of_a_parabola():
    rng = np.random.default_rng(0)
    clean = rng.standard_normal((20, 4, 3))
    assert mpjpe_mm(clean + [0.03, 0.04, 0.0], clean) == pytest.approx(50.0)
    assert accel_error_mm(clean + [0.03, 0.04, 0.0], clean) == pytest.approx(0.0, abs=1e-9)
    k = np.arange(20.0)
    bent = clean + (0.5 * 0.002 * k ** 2)[:, None, None] * np.array([0.0, 0.0, 1.0])
    assert accel_error_mm(bent, clean) == pytest.approx(2.0)
    holes = clean + 0.01
    holes[3, 1] = np.nan
    assert mpjpe_mm(holes, clean) == pytest.approx(10.0 * np.sqrt(3))


def test_skate_of_a_foot_sliding_at_a_known_speed():
    t = np.arange(31) / 30.0
    v = 0.3                                                 # m/s along x, 1 cm above the plane
    sliding = np.c_[v * t, np.zeros_like(t), np.full_like(t, 0.01)]
    lifted = np.c_[3 * v * t, np.zeros_like(t), np.full_like(t, 0.05)]    # above 2 cm: ignored
    feet = np.stack([sliding, lifted], axis=1)
    assert foot_skate_mm(feet, FLAT) == pytest.approx(1000 * v / 30)
    # the same on a tilted plane: only the in-plane motion counts
    n = np.array([np.sin(0.2), 0.0, np.cos(0.2)])
    e = np.array([np.cos(0.2), 0.0, -np.sin(0.2)])
    tilted = (v * t)[:, None] * e + 0.01 * n + 0.002 * np.sin(7 * t)[:, None] * n
    assert foot_skate_mm(tilted[:, None], (n, 0.0)) == pytest.approx(1000 * v / 30)
    assert np.isnan(foot_skate_mm(lifted[:, None], FLAT))


def test_penetration_of_a_foot_one_centimetre_below_the_plane():
    n = np.array([0.0, np.sin(0.1), np.cos(0.1)])
    offset = 0.25
    base = np.random.default_rng(2).standard_normal((40, 6, 3))
    base -= (base @ n - offset)[..., None] * n                # on the plane
    assert penetration_mm(base - 0.01 * n, (n, offset)) == pytest.approx(10.0)
    assert penetration_mm(base + 0.01 * n, (n, offset)) == pytest.approx(0.0)
    half = base.copy()
    half[:, :3] -= 0.01 * n
    assert penetration_mm(half, (n, offset)) == pytest.approx(5.0)


def test_float_is_the_lowest_foot_point_over_contact_frames():
    T = 10
    feet = np.zeros((T, 2, 3))
    feet[:, 0, 2] = 0.03
    feet[:, 1, 2] = 0.08
    contact = np.zeros(T, dtype=bool)
    contact[:6] = True
    feet[6:, :, 2] = 0.5                                      # flight frames do not count
    assert float_mm(feet, FLAT, contact) == pytest.approx(30.0)
    feet[:3, 0, 2] = -0.01                                    # touching/penetrating counts as 0
    assert float_mm(feet, FLAT, contact) == pytest.approx(15.0)


def test_angles_offset_and_root_force():
    tilt = np.radians(2.0)
    n = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    assert angle_deg(n, FLAT[0]) == pytest.approx(2.0)
    pelvis = np.array([[0.0, 0.0, 0.9], [0.0, 0.0, 1.0]])
    assert ground_offset_error_mm((FLAT[0], 0.01), FLAT, pelvis, pelvis) == pytest.approx(10.0)
    f = np.zeros((50, 3))
    f[:, 1] = 0.05 * 60.0 * 9.81
    assert root_force_rms_pct(f, 60.0) == pytest.approx(5.0)
    f[-2:] = np.nan                                           # undefined last frames are left out
    assert root_force_rms_pct(f, 60.0) == pytest.approx(5.0)


def test_grf_scores_of_a_scaled_copy_of_the_plates():
    t = np.linspace(0, 1, 61)
    fz = np.clip(800 * np.sin(2 * np.pi * t), 0, None)
    plates = {"left": {"force": np.c_[0 * t, 0 * t, fz], "cop": np.zeros((61, 3))}}
    s = grf_scores({"left": np.c_[0 * t, 0 * t, 1.1 * fz]}, plates, FLAT[0])
    assert s["grf_corr_left"] == pytest.approx(1.0)
    assert s["grf_peak_err_left_pct"] == pytest.approx(10.0)
    est = np.c_[0 * t, 0 * t, 1.1 * fz]
    est[-2:] = np.nan
    s = grf_scores({"left": est}, plates, FLAT[0])
    assert s["grf_corr_left"] == pytest.approx(1.0) and s["grf_peak_err_left_pct"] == pytest.approx(10.0)


def _clip(T=31, fps=30.0):
    """A standing body (pelvis 0.9 m, feet on z = 0.01) that does not move."""
    names = ("pelvis",) + FOOT_POINTS
    p = np.zeros((T, len(names), 3))
    p[:, 0, 2] = 0.9
    p[:, 1:, 0] = np.arange(6) * 0.05
    p[:, 1:, 2] = 0.01
    return Motion(fps=fps, up=(0, 0, 1), source="t", names=names, positions=p, reference_positions=p,
                  reference_ground=(FLAT[0], 0.0))


def test_score_uses_the_estimated_plane_and_pelvis_alignment():
    clip = _clip()
    assert clean_contact(clip).all()
    clean = np.asarray(clip.reference_positions)
    # a smoother-like output at 120 Hz: the clean body 2 cm lower, its plane 1 cm below the feet
    fine = np.repeat(clean[:1], 121, axis=0) - [0.0, 0.0, 0.02]
    out = Output(fps=120.0, names=clip.names, positions=fine, ground=(FLAT[0], -0.02),
                 gravity=np.array([0.0, 0.0, -1.0]), root_force=np.zeros((121, 3)), mass_kg=70.0)
    s = score(out, clip, root_relative=False)
    assert s["plane"] == "estimated" and s["coverage"] == 1.0
    assert s["mpjpe_mm"] == pytest.approx(20.0) and s["accel_mm"] == pytest.approx(0.0)
    assert s["float_mm"] == pytest.approx(10.0) and s["penetration_mm"] == pytest.approx(0.0)
    assert s["skate_mm"] == pytest.approx(0.0)
    assert s["ground_angle_deg"] == pytest.approx(0.0) and s["ground_offset_mm"] == pytest.approx(20.0)
    assert s["gravity_angle_deg"] == pytest.approx(0.0) and s["root_force_pct"] == 0.0
    # a baseline output (no plane) is scored against the true plane; pelvis-relative: aligned
    base = Output(fps=30.0, names=clip.names, positions=clean + [1.0, 2.0, 0.0])
    s = score(base, clip, root_relative=False)
    assert s["plane"] == "reference" and s["float_mm"] == pytest.approx(10.0)
    assert s["mpjpe_mm"] == pytest.approx(1000 * np.sqrt(5))
    s = score(base, clip, root_relative=True)
    assert s["plane"] == "none" and s["mpjpe_mm"] == pytest.approx(0.0) and np.isnan(s["float_mm"])


def test_sole_points_are_scored_beside_the_markers():
    clip = _clip()
    clean = np.asarray(clip.reference_positions)
    soles = np.zeros((31, 8, 3))
    soles[..., 0] = np.arange(8) * 0.03
    soles[:, :4, 2] = 0.004                                  # 4 mm above the plane, not moving
    soles[:, 4:, 2] = -0.002                                 # 2 mm below it
    out = Output(fps=30.0, names=clip.names, positions=clean, ground=(FLAT[0], 0.0), soles=soles)
    s = score(out, clip, root_relative=False)
    assert s["float_mm"] == pytest.approx(10.0)                               # markers at 1 cm
    assert s["float_sole_mm"] == pytest.approx(0.0)                           # lowest sole point below
    assert s["penetration_sole_mm"] == pytest.approx(1.0)                     # half the points 2 mm deep
    assert s["skate_sole_mm"] == pytest.approx(0.0)
    s = score(Output(fps=30.0, names=clip.names, positions=clean, ground=(FLAT[0], 0.0)), clip, False)
    assert np.isnan(s["float_sole_mm"])


def test_result_soles_are_the_body_contact_points_of_the_result_poses():
    from problems.mocap.lengths import body_for
    from problems.mocap.motion import JOINT_NAMES
    from problems.mocap.motion_file import read_motion
    from problems.smooth.corpus import DATA_DIR
    from problems.smooth.metrics import body_points, result_soles
    from problems.smooth.result import SmoothResult

    motion = read_motion(DATA_DIR / "opensim_gait2354_walk.h5")
    body = body_for(motion)
    q = np.repeat(np.asarray(body.reference_q(), dtype=float).reshape(1, -1), 5, axis=0)
    q[:, 0] += np.linspace(0.0, 0.4, 5)                                     # walking along x
    landmarks, soles = body_points(body, q)
    joints = landmarks[:, [body.landmark_names.index(n) for n in JOINT_NAMES]]
    assert soles.shape == (5, 8, 3)
    np.testing.assert_allclose(soles[4, :, 0] - soles[0, :, 0], 0.4, atol=1e-12)

    def result(j):
        z = np.zeros((5, 3))
        return SmoothResult(fps=30.0, t=np.arange(5) / 30.0, joint_names=JOINT_NAMES, joints=j, q=q,
                            q_names=body.q_names, ground_normal=np.array([0.0, 0.0, 1.0]), ground_offset=0.0,
                            gravity_direction=np.array([0.0, 0.0, -1.0]), contact={}, grf={}, cop={},
                            joint_torques=np.zeros((5, 23)), torque_names=(), root_force=z, root_torque=z,
                            energy={}, status="solved", reason="", iterations=0, mass_kg=body.total_mass)

    np.testing.assert_array_equal(result_soles(result(joints), motion), soles)
    assert result_soles(result(joints + 0.001), motion) is None           # not the body the result came from


def test_skate_is_per_30_hz_frame_whatever_the_output_rate():
    clip = _clip(T=61, fps=60.0)                               # 1 s of a 60 Hz clip
    t = np.arange(121) / 120.0
    fine = np.repeat(np.asarray(clip.reference_positions)[:1], 121, axis=0)
    fine[:, 1:, 0] += 0.3 * t[:, None]                         # every foot point slides at 0.3 m/s, 1 cm up
    out = Output(fps=120.0, names=clip.names, positions=fine, ground=(FLAT[0], 0.0))
    assert score(out, clip, root_relative=False)["skate_mm"] == pytest.approx(10.0)    # 0.3 m/s / 30 Hz


def test_clean_contact_uses_the_plates_when_there_are_any():
    clip = _clip(T=5)
    fz = np.array([0.0, 19.0, 21.0, 500.0, 0.0])               # N; contact above 20 N in total
    plates = {"left": {"force": np.c_[0 * fz, 0 * fz, fz], "cop": np.zeros((5, 3))},
              "right": {"force": np.c_[0 * fz, 0 * fz, np.where(fz == 500.0, 0.0, 0.5)], "cop": np.zeros((5, 3))}}
    with_plates = Motion(fps=clip.fps, up=(0, 0, 1), source="t", names=clip.names, positions=clip.positions,
                         reference_positions=clip.reference_positions, reference_ground=(FLAT[0], 0.0),
                         reference_grf=plates)
    np.testing.assert_array_equal(clean_contact(with_plates), [False, False, True, True, False])
    assert clean_contact(clip).all()                           # no plates: the feet 1 cm up are in contact


def test_the_start_row_is_the_smoothers_start_with_its_gap_fill(monkeypatch):
    """``kinematic_output(..., fill_foot_gaps=True)`` refits the fit by ``fill_gaps`` (as the smoother
    does with ``SmoothOptions.fill_foot_gaps``) and only then; the evaluation's ``start`` row asks for
    it exactly when the smoother's default does (the auditor's 16:14 request on 8eca87a)."""
    from pathlib import Path
    from types import SimpleNamespace

    from problems.mocap.motion_file import read_motion
    from problems.smooth import evaluation, metrics
    from problems.smooth.smoother import INIT_SMOOTHNESS_S, SmoothOptions

    m = read_motion(Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5")
    motion = Motion(m.fps, m.up, "first 0.2 s", m.names, np.array(m.positions)[:7], subject=m.subject)
    fit = metrics.fit_motion(motion, smoothness=INIT_SMOOTHNESS_S)
    calls = []

    def fill(mot, given, smoothness):
        calls.append((mot, given, smoothness))
        return given, []

    monkeypatch.setattr(metrics, "fit_motion", lambda mot, smoothness: fit)
    monkeypatch.setattr(metrics, "fill_gaps", fill)
    plain = metrics.kinematic_output(motion, INIT_SMOOTHNESS_S)
    assert calls == []
    filled = metrics.kinematic_output(motion, INIT_SMOOTHNESS_S, fill_foot_gaps=True)
    assert calls == [(motion, fit, INIT_SMOOTHNESS_S)]
    np.testing.assert_array_equal(filled.positions, plain.positions)     # the spy returns the fit unchanged

    asked = []
    monkeypatch.setattr(evaluation, "kinematic_output", lambda mot, s, fill=False: asked.append((s, fill)) or plain)
    monkeypatch.setattr(evaluation, "clean_soles", lambda mot: (None,))
    monkeypatch.setattr(evaluation, "output_of_motion", lambda mot, clean=False: plain)
    monkeypatch.setattr(evaluation, "_row", lambda clip, method, output, status, seconds: method)
    assert evaluation.reference_rows(SimpleNamespace(motion=motion)) == ["input", "clean", "start"]
    assert asked == [(INIT_SMOOTHNESS_S, SmoothOptions().fill_foot_gaps)]
