"""The filters a biomechanics user would compare the smoother against (issue 12 item 4).

Each baseline maps a :class:`Motion` to a :class:`Motion` at the input rate with the same
joints, the same frame count and the same metadata and references; only ``positions`` (and
so the confidence, 1 wherever a position is given) change. Every coordinate of every joint
is filtered independently along time. No baseline rejects outliers: they are plain filters.

Gaps (NaN): a joint observed in at least :data:`MIN_OBSERVED` frames is first completed by
linear interpolation in time between its observed frames, and held at its first / last
observed value before the first / after the last observation (no extrapolation of motion).
every baseline filters the completed track. (Fitting the GCV spline to the observed samples
only was tried: across a long gap, such as the corpus's missing foot, the near-interpolating
cubic follows the noisy end slopes and swings by up to 1 m.) A joint missing in every frame (or observed in fewer than ``MIN_OBSERVED`` frames)
stays missing (NaN).

* ``butterworth``: zero-lag 4th-order low-pass, the usual biomechanics definition (Winter):
  a 2nd-order digital Butterworth designed at :data:`BUTTERWORTH_CUTOFF_HZ` = 6 Hz
  (``scipy.signal.butter(2, 6, fs=fps)``, bilinear with pre-warping) run forward and backward
  (``scipy.signal.filtfilt``, odd padding of 3 x 3 = 9 frames; T - 1 frames on a clip of
  T <= 9 frames, which scipy's default refuses). The gain is the square of
  the 2nd-order filter's: ``|H(f)|^2``, 1/2 (-6 dB) at 6 Hz; the effective -3 dB cut-off is
  :func:`butterworth_effective_cutoff_hz` (5.04 Hz at 30 Hz, 4.87 Hz at 60 Hz, 4.83 Hz at 120 Hz sampling;
  4.82 Hz for the analogue filter).
* ``moving_average``: the centred 5-frame mean (the thesis's 5-frame smoother); within two
  frames of either end the window shrinks symmetrically (3 frames at the second and the
  last but one frame, the sample itself at the ends), so a linear track is reproduced exactly.
* ``gcv_spline``: Woltring's generalised cross-validation smoothing spline: a cubic smoothing
  spline whose penalty is chosen by GCV (``scipy.interpolate.make_smoothing_spline`` with
  ``lam=None``), fitted per coordinate to the completed track. The abscissa is the frame
  index, not the time in seconds: the family of splines is the same (the penalty scales by
  fps^3) and so is the GCV minimiser, but scipy searches the penalty on the linear interval
  (0, T), which holds the GCV minimum for unit spacing and misses it for spacing 1/fps (on
  the corpus walk in seconds it picked a near-straight line for a wrist, 141 mm RMS error
  against 35 mm for the unfiltered track).
"""

from __future__ import annotations

from dataclasses import replace
from types import MappingProxyType
from typing import Callable, Mapping

import numpy as np
from scipy.interpolate import make_smoothing_spline
from scipy.signal import butter, filtfilt

from problems.mocap.motion import Motion

BUTTERWORTH_CUTOFF_HZ = 6.0
BUTTERWORTH_DESIGN_ORDER = 2          # run twice (forward-backward): effective order 4
MOVING_AVERAGE_FRAMES = 5
MIN_OBSERVED = 5                      # fewest observed frames a joint needs to be filtered


def fill_gaps(track: np.ndarray) -> np.ndarray:
    """(T, ...) track with NaN frames -> completed copy: linear interpolation between
    observed frames, hold of the first / last observed value at the ends. All-NaN columns
    stay NaN. A frame of a column counts as observed when it is finite."""
    x = np.asarray(track, dtype=np.float64)
    flat = x.reshape(x.shape[0], -1).copy()
    frames = np.arange(x.shape[0], dtype=np.float64)
    for c in range(flat.shape[1]):
        ok = np.isfinite(flat[:, c])
        if ok.any() and not ok.all():
            flat[:, c] = np.interp(frames, frames[ok], flat[ok, c])
    return flat.reshape(x.shape)


def butterworth_gain(f_hz: np.ndarray | float, fps: float, cutoff_hz: float = BUTTERWORTH_CUTOFF_HZ) -> np.ndarray:
    """Analytic amplitude gain of the zero-lag filter at ``f_hz``: ``|H(e^{i 2 pi f / fps})|^2``
    of the 2nd-order digital design (forward-backward squares the magnitude, zero phase)."""
    b, a = butter(BUTTERWORTH_DESIGN_ORDER, cutoff_hz, fs=fps)
    z = np.exp(-2j * np.pi * np.asarray(f_hz, dtype=np.float64) / fps)
    h = np.polyval(b[::-1], z) / np.polyval(a[::-1], z)
    return np.abs(h) ** 2


def butterworth_effective_cutoff_hz(fps: float, cutoff_hz: float = BUTTERWORTH_CUTOFF_HZ) -> float:
    """Frequency (Hz) where the zero-lag filter's gain is 1/sqrt(2) (-3 dB), by bisection."""
    lo, hi = 0.0, cutoff_hz
    target = 1.0 / np.sqrt(2.0)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if butterworth_gain(mid, fps, cutoff_hz) > target else (lo, mid)
    return 0.5 * (lo + hi)


def _usable(x: np.ndarray) -> np.ndarray:
    """(J,) bool: joints observed in at least MIN_OBSERVED frames."""
    return np.isfinite(x[:, :, 0]).sum(axis=0) >= MIN_OBSERVED


def _with_positions(motion: Motion, positions: np.ndarray) -> Motion:
    return replace(motion, positions=positions, confidence=None)


def butterworth(motion: Motion) -> Motion:
    """Zero-lag 4th-order Butterworth low-pass at 6 Hz (module docstring)."""
    x = np.array(motion.positions, dtype=np.float64)
    out = np.full_like(x, np.nan)
    b, a = butter(BUTTERWORTH_DESIGN_ORDER, BUTTERWORTH_CUTOFF_HZ, fs=motion.fps)
    use = _usable(x)
    if use.any():
        pad = min(3 * max(len(a), len(b)), x.shape[0] - 1)         # scipy's default 9, shorter on short clips
        out[:, use] = filtfilt(b, a, fill_gaps(x[:, use]), axis=0, padlen=pad)
    return _with_positions(motion, out)


def centred_moving_average(track: np.ndarray, frames: int = MOVING_AVERAGE_FRAMES) -> np.ndarray:
    """Centred mean over ``frames`` (odd) along axis 0; the window shrinks symmetrically at
    the ends (half-width min(h, k, T-1-k) at frame k)."""
    if frames % 2 != 1:
        raise ValueError(f"the moving-average window must be odd, got {frames}")
    x = np.asarray(track, dtype=np.float64)
    T, h = x.shape[0], frames // 2
    c = np.concatenate([np.zeros((1, *x.shape[1:])), np.cumsum(x, axis=0)])
    k = np.arange(T)
    w = np.minimum(h, np.minimum(k, T - 1 - k))
    sums = c[k + w + 1] - c[k - w]
    return sums / (2 * w + 1).reshape(-1, *([1] * (x.ndim - 1)))


def moving_average(motion: Motion) -> Motion:
    """Centred 5-frame moving average of the gap-filled track (module docstring)."""
    x = np.array(motion.positions, dtype=np.float64)
    out = np.full_like(x, np.nan)
    use = _usable(x)
    if use.any():
        out[:, use] = centred_moving_average(fill_gaps(x[:, use]))
    return _with_positions(motion, out)


def gcv_spline_track(y: np.ndarray) -> np.ndarray:
    """GCV cubic smoothing spline of the equally spaced samples ``y`` (T, ...) against the
    frame index, each column with its own GCV penalty, evaluated at the frames."""
    frames = np.arange(y.shape[0], dtype=np.float64)
    return make_smoothing_spline(frames, y, lam=None)(frames)


def gcv_spline(motion: Motion) -> Motion:
    """Woltring's GCV smoothing spline per coordinate of the gap-filled track (module docstring)."""
    x = np.array(motion.positions, dtype=np.float64)
    out = np.full_like(x, np.nan)
    for j in np.flatnonzero(_usable(x)):
        out[:, j] = gcv_spline_track(fill_gaps(x[:, j]))
    return _with_positions(motion, out)


BASELINES: Mapping[str, Callable[[Motion], Motion]] = MappingProxyType({
    "butterworth": butterworth,
    "moving_average": moving_average,
    "gcv_spline": gcv_spline,
})
"""The baselines by name (issue 12): each Motion -> Motion at the input rate."""
