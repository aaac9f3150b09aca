"""``python -m problems.smooth.accel_floor [--run DIR]``: how far the acceleration target of
issue 12 item 5 (acceleration error at most half of the 6 Hz Butterworth's) can be reached at
all, per corpus case (:mod:`problems.smooth.corpus`, seed 0, whole clips; no smoothing).

Per case, in mm/frame^2 at the clip's frames (pelvis-relative on ``-relative`` cases, as
:func:`problems.smooth.metrics.score`):

* the clean clip's own mean |acceleration| (:func:`clean_acceleration_mm`): the acceleration
  error of ANY output whose acceleration is zero (a frozen or linearly moving body); where it
  is below half of Butterworth's error, an output that just does not add acceleration meets
  the target; where it is above, the output must recover the true accelerations;
* the 6 Hz Butterworth baseline's error and half of it (the target);
* the best zero-lag Butterworth in hindsight (:func:`best_butterworth`): the cutoff chosen on
  the TRUTH from ``CUTOFFS_HZ``, a floor for linear filters of this family;
* with ``--run`` (a results directory of :mod:`problems.smooth.evaluation`): the smoother's
  3 Hz start and the smoother's rows of that run, as ratios to Butterworth.

Takes about 20 s (the corpus is built in memory).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy.signal import butter, filtfilt

from problems.common.cli import Parser
from problems.smooth import baselines
from problems.smooth.accel_diagnosis import acceleration
from problems.smooth.corpus import CorpusClip, build_corpus
from problems.smooth.metrics import accel_error_mm, mpjpe_mm

CUTOFFS_HZ = tuple(0.5 * k for k in range(1, 31))
"""Cutoffs (Hz) searched by :func:`best_butterworth` (those below 0.45 fps are used)."""


def _aligned(positions: np.ndarray, names: Sequence[str], relative: bool) -> np.ndarray:
    p = np.asarray(positions, float)
    if not relative:
        return p
    k = list(names).index("pelvis")
    return p - p[:, k:k + 1]


def clean_acceleration_mm(clean: np.ndarray) -> float:
    """Mean over interior frames and joints of |a| (mm/frame^2) of ``clean`` ((T, J, 3) m):
    :func:`problems.smooth.metrics.accel_error_mm` of any zero-acceleration output."""
    return 1000.0 * float(np.nanmean(np.linalg.norm(acceleration(np.asarray(clean, float)), axis=-1)))


def butterworth_at(track: np.ndarray, fps: float, cutoff_hz: float) -> np.ndarray:
    """The 6 Hz baseline's filter (:func:`problems.smooth.baselines.butterworth`: zero lag,
    gaps filled, joints observed too rarely left NaN) at another cutoff (Hz)."""
    x = np.array(track, dtype=np.float64)
    out = np.full_like(x, np.nan)
    b, a = butter(baselines.BUTTERWORTH_DESIGN_ORDER, cutoff_hz, fs=fps)
    use = baselines._usable(x)
    if use.any():
        pad = min(3 * max(len(a), len(b)), x.shape[0] - 1)
        out[:, use] = filtfilt(b, a, baselines.fill_gaps(x[:, use]), axis=0, padlen=pad)
    return out


def best_butterworth(clip: CorpusClip) -> tuple[float, float, float]:
    """(acceleration error mm/frame^2, cutoff Hz, MPJPE mm) of the Butterworth whose cutoff
    (of ``CUTOFFS_HZ``) gives the lowest acceleration error against the clean clip."""
    m, names = clip.motion, list(clip.motion.names)
    clean = _aligned(m.reference_positions, names, clip.root_relative)
    best = (np.inf, np.nan, np.nan)
    for cutoff in (c for c in CUTOFFS_HZ if c < 0.45 * m.fps):
        p = _aligned(butterworth_at(m.positions, m.fps, cutoff), names, clip.root_relative)
        err = accel_error_mm(p, clean)
        if err < best[0]:
            best = (err, cutoff, mpjpe_mm(p, clean))
    return best


def floor_row(clip: CorpusClip, run: Path | None = None) -> dict[str, float | str]:
    """The numbers of the module docstring for one corpus clip (ratios to Butterworth's)."""
    m, names = clip.motion, list(clip.motion.names)
    clean = _aligned(m.reference_positions, names, clip.root_relative)
    bw = accel_error_mm(_aligned(baselines.butterworth(m).positions, names, clip.root_relative), clean)
    best, cutoff, best_mpjpe = best_butterworth(clip)
    row: dict[str, float | str] = {"case": clip.name, "fps": m.fps, "clean_accel_mm": clean_acceleration_mm(clean),
                                   "butterworth_mm": bw, "target_mm": bw / 2.0, "best_butterworth_mm": best,
                                   "best_cutoff_hz": cutoff, "best_butterworth_mpjpe_mm": best_mpjpe}
    if run is not None and (run / "clips" / f"{clip.name}.json").exists():
        rows = {r["method"]: r for r in json.loads((run / "clips" / f"{clip.name}.json").read_text())["rows"]}
        for method in ("start", "smoother"):
            if method in rows:
                row[f"{method}_mm"] = float(rows[method]["accel_mm"])
    return row


def format_row(row: dict[str, float | str]) -> str:
    """One printed line of :func:`floor_row`."""
    bw = float(row["butterworth_mm"])
    text = (f"{row['case']:31s} {row['fps']:3.0f} Hz | clean |a| {row['clean_accel_mm']:6.2f} ({row['clean_accel_mm'] / bw:4.2f}x) "
            f"| Butterworth 6 Hz {bw:6.2f}, target {row['target_mm']:6.2f} | best Butterworth {row['best_butterworth_mm']:6.2f} "
            f"({row['best_butterworth_mm'] / bw:4.2f}x) at {row['best_cutoff_hz']:4.1f} Hz, MPJPE {row['best_butterworth_mpjpe_mm']:5.1f}")
    for method in ("start", "smoother"):
        if f"{method}_mm" in row:
            text += f" | {method} {row[f'{method}_mm']:6.2f} ({row[f'{method}_mm'] / bw:4.2f}x)"
    return text


def main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="python -m problems.smooth.accel_floor", description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, default=None,
                        help="results directory of problems.smooth.evaluation whose start and smoother rows to add")
    args = parser.parse_args(argv)
    if args.run is not None and not (args.run / "clips").is_dir():
        parser.error(f"--run {args.run}: no clips/ directory there")
    print("acceleration error (mm/frame^2) and its floor per corpus case; ratios to the 6 Hz Butterworth's")
    for clip in build_corpus(0):
        print(format_row(floor_row(clip, args.run)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
