"""problems.smooth.accel_diagnosis on hand-made arrays: the band split adds up and puts a
zig-zag at the top band, the noise pass-through of the input / the clean clip / half the
noise, and the low-pass of poses."""

from __future__ import annotations

import numpy as np
import pytest

from problems.smooth.accel_diagnosis import acceleration, band_rms_mm, lowpass_poses, noise_pass_through


def _whole_rms_mm(pred, clean):
    a = acceleration(pred - clean)
    return 1000.0 * np.sqrt(np.mean(np.sum(a ** 2, axis=-1)))


def test_bands_add_up_and_a_zigzag_is_at_nyquist():
    rng = np.random.default_rng(3)
    T, fps = 42, 30.0          # 40 second differences: 15 Hz is an FFT bin
    clean = rng.normal(size=(T, 4, 3)) * 0.01
    noisy = clean + rng.normal(size=(T, 4, 3)) * 0.003
    bands = band_rms_mm(noisy, clean, fps)
    assert [(lo, hi) for lo, hi, _ in bands] == [(0, 3), (3, 6), (6, 10), (10, 15)]
    assert sum(r ** 2 for *_, r in bands) == pytest.approx(_whole_rms_mm(noisy, clean) ** 2, rel=1e-10)
    # a 2 mm zig-zag on one coordinate: second differences +-8 mm, all at 15 Hz (the last band)
    zig = clean.copy()
    zig[:, 0, 0] += 0.002 * (-1.0) ** np.arange(T)
    bands = band_rms_mm(zig, clean, fps, edges=(0.0, 14.0))
    assert bands[0][2] == pytest.approx(0.0, abs=1e-9)
    assert bands[1][2] == pytest.approx(8.0 / 2.0, rel=1e-9)     # one coordinate of 4 joints: sqrt(64 / 4)
    assert [(lo, hi) for lo, hi, _ in band_rms_mm(zig, clean, 60.0)][-1] == (15, 30)
    with pytest.raises(ValueError):
        band_rms_mm(zig, clean, fps, edges=(1.0, 3.0))


def test_bands_treat_missing_points_as_zero_error():
    T = 20
    clean = np.zeros((T, 2, 3))
    pred = clean.copy()
    pred[:, 1] = np.nan
    assert all(r == 0.0 for *_, r in band_rms_mm(pred, clean, 30.0))


def test_noise_pass_through_by_hand():
    rng = np.random.default_rng(5)
    clean = rng.normal(size=(30, 3, 3))
    noisy = clean + rng.normal(size=clean.shape) * 0.02
    noisy[4, 1] = np.nan                       # a missing point is left out
    assert noise_pass_through(noisy, clean, noisy) == pytest.approx(1.0)
    assert noise_pass_through(clean, clean, noisy) == 0.0
    half = clean + 0.5 * (np.nan_to_num(noisy) - clean)
    assert noise_pass_through(half, clean, noisy) == pytest.approx(0.5)
    with pytest.raises(ValueError):
        noise_pass_through(clean, clean, clean)


def test_lowpass_poses_keeps_lines_and_unit_quaternions():
    T = 9
    t = np.arange(T, dtype=float)
    angle = 0.1 * t + 0.05 * (-1.0) ** t      # a rotation about z with a zig-zag
    q = np.column_stack([0.3 * t, np.cos(angle / 2), np.zeros(T), np.zeros(T), np.sin(angle / 2)])
    assert np.allclose(lowpass_poses(q, (1,), 0.0), q, rtol=0, atol=1e-15)
    full = lowpass_poses(q, (1,), 1.0)
    assert np.allclose(full[:, 0], q[:, 0])                        # a straight line stays
    assert np.allclose(np.linalg.norm(full[:, 1:5], axis=1), 1.0)
    assert np.allclose(full[[0, -1]], q[[0, -1]], rtol=0, atol=1e-15)  # ends kept
    zig = np.abs(acceleration(2 * np.arctan2(q[:, 4], q[:, 1]))).mean()
    smoothed = np.abs(acceleration(2 * np.arctan2(full[:, 4], full[:, 1]))[1:-1]).mean()
    assert smoothed < 0.01 * zig                                    # [1,2,1]/4 cancels the 2-frame zig-zag
