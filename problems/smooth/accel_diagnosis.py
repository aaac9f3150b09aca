"""Where a smoothed motion's acceleration error comes from (issue 12 item 5: the smoother's
acceleration error is above Butterworth's and above its own 3 Hz start's).

Three measurements on arrays, printed by ``python -m problems.smooth.truth_check``:

* :func:`band_rms_mm`: the acceleration error a(pred - clean) (second differences at the
  clip's frames, mm/frame^2) split into frequency bands by an FFT over the frames; the
  bands' mean squares add up to the whole's (each band is the inverse FFT of its bins), so
  the split says at which frequencies the error sits: a frame-to-frame zig-zag is at the
  top band (the clip's Nyquist frequency), a wrong slow trajectory in the lowest.
* :func:`noise_pass_through`: beta = <a(pred - clean), a(obs - clean)> / |a(obs - clean)|^2
  over the observed points: the share of the input's acceleration noise the output keeps
  (1: the input itself, 0: none, or error uncorrelated with the noise). An output whose
  acceleration error is large with a small beta makes its own error; it is not fitting
  the noise.
* :func:`lowpass_poses`: pose sequences moved toward their [1, 2, 1] / 4 moving average in
  time (the ends kept, quaternion blocks renormalised): the energy of a result and of its
  low-passed copy at the same environment say which terms hold a zig-zag in place.

Measured with it (HEAD 83ca429, first second of the corpus clips, threads 1; board 17:47):
the DeepMimic walk's 30 Hz stage raises the error from 13.8 (start) to 20.4, mostly in
6-15 Hz (start 10.9 / 11.2, result 15.7 / 17.8 mm/frame^2 in 6-10 / 10-15 Hz) with beta
0.13 (Butterworth 0.24); low-passing its result by 25 % raises E_root by 1613 (energy
3873) and lowers only E_pose: the root-wrench term holds the zig-zag.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

GROUPS: Mapping[str, tuple[str, ...]] = {
    "pelvis/trunk/head": ("pelvis", "lumbar", "neck", "head"),
    "arms": ("l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist"),
    "hips/knees": ("l_hip", "r_hip", "l_knee", "r_knee"),
    "feet": ("l_ankle", "r_ankle", "l_heel", "r_heel", "l_toe", "r_toe", "l_mtp", "r_mtp"),
}
"""Joint groups of the per-group lines of truth_check and accel_where (FORMATS.md joint names)."""

BAND_EDGES_HZ: tuple[float, ...] = (0.0, 3.0, 6.0, 10.0, 15.0)
"""Lower band edges (Hz); the last band runs to the clip's Nyquist frequency fps / 2."""


def acceleration(p: np.ndarray) -> np.ndarray:
    """Second differences p[k+1] - 2 p[k] + p[k-1] (per frame^2) of (T, ...) arrays."""
    return p[2:] - 2.0 * p[1:-1] + p[:-2]


def band_rms_mm(pred: np.ndarray, clean: np.ndarray, fps: float,
                edges: Sequence[float] = BAND_EDGES_HZ) -> list[tuple[float, float, float]]:
    """(low Hz, high Hz, RMS mm/frame^2) per band of the acceleration error of ``pred``
    against ``clean`` ((T, J, 3) m at ``fps``): RMS over frames and joints of the error
    vector's band component; points NaN in either count as zero error. The squares of the
    RMS values sum to the mean square of the whole error (module docstring). Bands start
    at the ``edges`` (increasing, the first 0) below fps / 2, each up to the next, the last
    up to and including fps / 2."""
    if len(edges) == 0 or edges[0] != 0.0 or any(b <= a for a, b in zip(edges, edges[1:])):
        raise ValueError(f"band edges must start at 0 and increase, got {tuple(edges)}")
    a = acceleration(np.asarray(pred, float) - np.asarray(clean, float))
    a = np.where(np.isfinite(a), a, 0.0)
    n = a.shape[0]
    spectrum = np.fft.rfft(a, axis=0)
    freq = np.fft.rfftfreq(n, 1.0 / fps)
    lows = [e for e in edges if e < fps / 2.0]
    highs = lows[1:] + [np.inf]
    out = []
    for low, high in zip(lows, highs):
        mask = (freq >= low) & (freq < high)
        part = np.fft.irfft(spectrum * mask.reshape(-1, *([1] * (a.ndim - 1))), n=n, axis=0)
        rms = 1000.0 * float(np.sqrt(np.mean(np.sum(part ** 2, axis=-1))))
        out.append((float(low), float(min(high, fps / 2.0)), rms))
    return out


def noise_pass_through(pred: np.ndarray, clean: np.ndarray, observed: np.ndarray) -> float:
    """beta of the module docstring: the least-squares share of the input's acceleration
    noise a(observed - clean) in the output's acceleration error a(pred - clean), over the
    entries finite in both (all (T, J, 3) m)."""
    e = acceleration(np.asarray(pred, float) - np.asarray(clean, float))
    n = acceleration(np.asarray(observed, float) - np.asarray(clean, float))
    ok = np.isfinite(e) & np.isfinite(n)
    den = float(np.sum(n[ok] ** 2))
    if den == 0.0:
        raise ValueError("the input has no acceleration noise at the points scored")
    return float(np.sum(e[ok] * n[ok])) / den


def lowpass_poses(q: np.ndarray, quaternion_offsets: Sequence[int], amount: float) -> np.ndarray:
    """Poses (T, n_q) moved by ``amount`` (0: unchanged, 1: all the way) toward their
    [1, 2, 1] / 4 average over neighbouring frames; the first and last frames are kept and
    every quaternion block (4 coordinates from each offset) is renormalised."""
    q = np.asarray(q, float)
    average = q.copy()
    average[1:-1] = 0.25 * q[:-2] + 0.5 * q[1:-1] + 0.25 * q[2:]
    out = q + amount * (average - q)
    for o in quaternion_offsets:
        out[:, o:o + 4] /= np.linalg.norm(out[:, o:o + 4], axis=1, keepdims=True)
    return out
