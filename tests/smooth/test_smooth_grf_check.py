"""problems.smooth.grf_check: the per-foot / per-stance GRF analysis on hand-made forces (no solve)."""

import numpy as np
import pytest

from problems.smooth.grf_check import analyse, main, runs, start_lines


def _arrays(shift: int = 0, scale: float = 1.0) -> dict:
    t = np.arange(73) / 60.0
    left = np.clip(800 * np.sin(2 * np.pi * t / 1.1), 0, None)
    right = np.clip(800 * np.sin(2 * np.pi * (t / 1.1 + 0.5)), 0, None)
    return {"t": t, "plate_left": left, "plate_right": right, "left": scale * left,
            "right": np.roll(right, shift), "root_z": np.zeros(73),
            "m_accel_z": scale * left + np.roll(right, shift) - 70 * 9.81, "mass_kg": np.array(70.0)}


def test_runs_are_inclusive_ranges():
    assert runs(np.array([0, 1, 1, 0, 1], bool)) == [(1, 2), (4, 4)]
    assert runs(np.zeros(3, bool)) == []


def test_exact_forces_score_one_and_scaled_peak_scores_its_error():
    lines = analyse(_arrays(scale=0.9))
    assert lines[1].startswith("left: r 1.000") and "stance peak error 10.0 %" in lines[1]
    right = next(line for line in lines if line.startswith("right:"))
    assert "r 1.000" in right and "stance peak error 0.0 %" in right
    # Newton's identity holds on these arrays by construction: the check reads 0
    assert any("GRF + root - m (a + g) RMS 0.0 N" in line for line in lines)


def test_a_shifted_foot_loses_correlation_and_shows_one_sided_frames():
    right = next(line for line in analyse(_arrays(shift=3)) if line.startswith("right:"))
    assert "r 1.000" not in right and "loaded by the smoother only: 3 frames" in right


def test_load_of_a_bad_file_is_a_usage_error(tmp_path, capsys):
    bad = tmp_path / "x.npz"
    bad.write_text("not npz")
    with pytest.raises(SystemExit) as exc:
        main(["--load", str(bad)])
    assert exc.value.code == 2 and "not a grf_check --save file" in capsys.readouterr().err


def test_load_reprints_a_saved_analysis(tmp_path, capsys):
    path = tmp_path / "a.npz"
    np.savez(path, **_arrays(scale=0.9))
    assert main(["--load", str(path)]) == 0
    assert "stance peak error 10.0 %" in capsys.readouterr().out


def test_a_miss_in_the_first_frames_is_gone_without_them():
    a = _arrays()
    a["left"] = a["left"].copy()
    a["left"][:6] *= 0.3                        # the first stance under-loaded in frames 0-5 only
    full = analyse(a)[1]
    assert not full.startswith("left: r 1.000")
    lines = start_lines(a, skips=(6,))
    assert lines[0].startswith("without the first 6 frames: r L 1.000 R 1.000")


def test_frames_list_forces_and_the_com_budget(tmp_path, capsys):
    path = tmp_path / "a.npz"
    np.savez(path, **_arrays(scale=0.9))
    assert main(["--load", str(path), "--frames", "10-12"]) == 0
    out = capsys.readouterr().out.splitlines()
    rows = [line for line in out if line.startswith("   1")]
    assert [r.split(":")[0].strip() for r in rows] == ["10", "11", "12"]
    a = _arrays(scale=0.9)
    plates = a["plate_left"][11] + a["plate_right"][11]
    assert f"total {a['left'][11] + a['right'][11]:6.0f} / {plates:6.0f}" in rows[1]
    assert f"m a {a['m_accel_z'][11]:6.0f} / {plates - 70 * 9.80665:6.0f}" in rows[1]


def test_a_bad_frame_range_is_a_usage_error(tmp_path, capsys):
    path = tmp_path / "a.npz"
    np.savez(path, **_arrays())
    with pytest.raises(SystemExit) as exc:
        main(["--load", str(path), "--frames", "12-10"])
    assert exc.value.code == 2 and "--frames must be A-B" in capsys.readouterr().err
