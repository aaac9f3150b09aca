"""problems.smooth.accel_floor: the clean acceleration by hand, its Butterworth is the
baseline's at 6 Hz, the best cutoff is never worse than 6 Hz, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from problems.mocap.motion_file import read_motion
from problems.smooth import baselines
from problems.smooth.accel_floor import (CUTOFFS_HZ, best_butterworth, butterworth_at, clean_acceleration_mm,
                                         floor_row, format_row, main)
from problems.smooth.corpus import DATA_DIR, build_clip
from problems.smooth.metrics import accel_error_mm


def test_clean_acceleration_of_a_parabola_by_hand():
    """p_k = 1 mm * k^2 along x: second difference 2 mm/frame^2 at every interior frame; a
    second joint at rest adds 0: mean 1 mm/frame^2, = the error of a frozen output."""
    k = np.arange(8.0)
    clean = np.zeros((8, 2, 3))
    clean[:, 0, 0] = 0.001 * k ** 2
    assert clean_acceleration_mm(clean) == pytest.approx(1.0)
    assert accel_error_mm(np.zeros_like(clean), clean) == pytest.approx(clean_acceleration_mm(clean))


def test_floor_of_a_short_corpus_clip():
    clip = build_clip(read_motion(DATA_DIR / "deepmimic_jump.h5"), "deepmimic_jump", "global", 0, seconds=0.5)
    m = clip.motion
    assert np.allclose(butterworth_at(m.positions, m.fps, 6.0), baselines.butterworth(m).positions, equal_nan=True)
    assert 6.0 in CUTOFFS_HZ
    row = floor_row(clip)
    best, cutoff, _ = best_butterworth(clip)
    assert best == row["best_butterworth_mm"] <= row["butterworth_mm"] and cutoff in CUTOFFS_HZ
    assert row["target_mm"] == pytest.approx(row["butterworth_mm"] / 2)
    assert row["case"] in format_row(row) and "start" not in format_row(row)


def test_bad_run_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["--run", str(tmp_path / "nope")])
    assert info.value.code == 2 and capsys.readouterr().err.startswith("error: ")
