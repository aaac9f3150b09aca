"""The baseline filters: known responses, gap handling, metadata kept."""

from __future__ import annotations

import numpy as np
import pytest

from problems.mocap.motion import Motion
from problems.smooth.baselines import (BASELINES, butterworth_effective_cutoff_hz, butterworth_gain,
                                       centred_moving_average, fill_gaps)


def _motion(track: np.ndarray, fps: float, names=("pelvis",)) -> Motion:
    """A motion whose joints all follow ``track`` (T,) on x (y, z constant)."""
    T = len(track)
    p = np.zeros((T, len(names), 3))
    p[:, :, 0] = track[:, None]
    p[:, :, 2] = 1.0
    return Motion(fps=fps, up=(0, 0, 1), source="test", names=tuple(names), positions=p,
                  reference_ground=((0.0, 0.0, 1.0), 0.0))


def _closed_form_gain(f, fs, fc=6.0):
    """Forward-backward 2nd-order Butterworth by the bilinear transform with pre-warping:
    |H|^2 = 1 / (1 + (tan(pi f / fs) / tan(pi fc / fs))^4)."""
    return 1.0 / (1.0 + (np.tan(np.pi * f / fs) / np.tan(np.pi * fc / fs)) ** 4)


@pytest.mark.parametrize("fs", [30.0, 60.0, 120.0])
def test_butterworth_gain_is_the_closed_form(fs):
    f = np.array([0.5, 2.0, 4.0, 6.0, 9.0, 12.0])
    np.testing.assert_allclose(butterworth_gain(f, fs), _closed_form_gain(f, fs), rtol=1e-9, atol=1e-12)
    assert butterworth_gain(6.0, fs) == pytest.approx(0.5, abs=1e-12)
    fc3 = butterworth_effective_cutoff_hz(fs)
    assert _closed_form_gain(fc3, fs) == pytest.approx(2 ** -0.5, abs=1e-9)


@pytest.mark.parametrize("f_hz", [1.5, 4.0, 9.0, 12.0])
def test_butterworth_passes_or_attenuates_a_sinusoid_by_its_gain(f_hz):
    fs = 60.0
    t = np.arange(1200) / fs
    out = BASELINES["butterworth"](_motion(np.sin(2 * np.pi * f_hz * t), fs)).positions[:, 0, 0]
    mid = slice(200, 1000)                    # away from the filtfilt edge transients
    fit = np.linalg.lstsq(np.c_[np.sin(2 * np.pi * f_hz * t[mid]), np.cos(2 * np.pi * f_hz * t[mid])],
                          out[mid], rcond=None)[0]
    assert np.hypot(*fit) == pytest.approx(_closed_form_gain(f_hz, fs), abs=1e-4)
    assert abs(fit[1]) < 1e-4                 # zero phase


def test_moving_average_is_exact_on_a_linear_track_and_has_the_dirichlet_gain():
    fs = 30.0
    line = 0.3 + 1.7 * np.arange(40) / fs
    out = BASELINES["moving_average"](_motion(line, fs, names=("pelvis", "l_toe"))).positions
    np.testing.assert_allclose(out[:, :, 0], np.c_[line, line], atol=1e-12)
    np.testing.assert_allclose(out[:, :, 2], 1.0, atol=1e-12)
    w = 2 * np.pi * 3.0 / fs
    x = np.cos(w * np.arange(300))
    gain = (1 + 2 * np.cos(w) + 2 * np.cos(2 * w)) / 5
    np.testing.assert_allclose(centred_moving_average(x)[2:-2], gain * x[2:-2], atol=1e-12)


def test_gcv_spline_recovers_a_smooth_function_better_than_the_noise():
    fs = 60.0
    t = np.arange(240) / fs
    truth = 0.2 * np.sin(2 * np.pi * 0.8 * t) + 0.05 * t
    sigma = 0.02
    noisy = truth + sigma * np.random.default_rng(1).standard_normal(len(t))
    out = BASELINES["gcv_spline"](_motion(noisy, fs)).positions[:, 0, 0]
    rms = np.sqrt(np.mean((out - truth) ** 2))
    assert rms < 0.4 * sigma


def test_gaps_are_filled_linearly_and_held_at_the_ends():
    x = np.array([np.nan, 1.0, np.nan, np.nan, 4.0, np.nan])
    np.testing.assert_array_equal(fill_gaps(x), [1.0, 1.0, 2.0, 3.0, 4.0, 4.0])
    assert np.all(np.isnan(fill_gaps(np.full(4, np.nan))))


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_every_baseline_keeps_rate_joints_and_references_and_missing_joints_stay_missing(name):
    fs = 30.0
    T = 60
    t = np.arange(T) / fs
    p = np.zeros((T, 3, 3))
    p[:, 0, 0] = t
    p[:, 1, 0] = np.sin(t)
    p[10:14, 0] = np.nan
    p[:, 2] = np.nan                            # a joint missing in every frame
    m = Motion(fps=fs, up=(0, 0, 1), source="s", names=("pelvis", "l_toe", "r_toe"), positions=p,
               reference_ground=((0.0, 0.0, 1.0), -0.5), reference_positions=np.zeros((T, 3, 3)))
    out = BASELINES[name](m)
    assert out.fps == fs and out.names == m.names and out.positions.shape == p.shape
    assert np.all(np.isfinite(out.positions[:, :2])) and np.all(np.isnan(out.positions[:, 2]))
    assert out.reference_ground[1] == -0.5 and out.reference_positions is not None
    np.testing.assert_allclose(out.positions[:, 0, 0], t, atol=2e-3)   # a line stays a line


@pytest.mark.parametrize("name", sorted(BASELINES))
@pytest.mark.parametrize("T", [5, 9, 10])
def test_every_baseline_takes_a_clip_as_short_as_the_smoother_does(name, T):
    """The CLI's --baselines runs them on any clip the smoother takes (8 frames failed in
    scipy's filtfilt, whose default padding needs more than 9)."""
    t = np.arange(T) / 30.0
    p = np.zeros((T, 1, 3))
    p[:, 0, 0] = 0.5 + 2.0 * t
    m = Motion(fps=30.0, up=(0, 0, 1), source="s", names=("pelvis",), positions=p)
    np.testing.assert_allclose(BASELINES[name](m).positions[:, 0, 0], 0.5 + 2.0 * t, atol=2e-3)   # as above
