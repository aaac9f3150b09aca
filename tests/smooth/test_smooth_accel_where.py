"""problems.smooth.accel_where: the per-joint, per-frame and contact-instant split of the
acceleration error, on hand-built arrays (no solve)."""

import numpy as np
import pytest

from problems.smooth import accel_where as aw

NAMES = ("pelvis", "l_ankle", "r_ankle")


def _arrays(T: int = 40) -> dict[str, np.ndarray]:
    t = np.arange(T) / 60.0
    clean = np.zeros((T, len(NAMES), 3))
    clean[:, :, 0] = 1.2 * t[:, None]                    # uniform walk: zero acceleration
    result = clean.copy()
    result[20, 1, 2] += 0.004                             # one 4 mm bump of the left ankle at frame 20
    butterworth = clean.copy()
    butterworth[10, 2, 2] += 0.002                        # a 2 mm bump of the right ankle: 2, -4, 2 at frames 9-11
    contact = np.zeros(T, bool)
    contact[20:] = True                                   # the clean left foot lands at frame 20
    return {"fps": np.array(60.0), "names": np.array(NAMES), "clean": clean, "observed": clean.copy(),
            "start": clean.copy(), "result": result, "butterworth": butterworth,
            "grf_left": np.where(contact, 500.0, 0.0), "grf_right": np.full(T, 300.0),
            "clean_contact_left": contact, "clean_contact_right": np.ones(T, bool), "mass_kg": np.array(70.0),
            "relative": np.array(False), "ground_normal": np.array([0.0, 0.0, 1.0]),
            "gravity": np.array([0.0, np.sin(np.radians(1.0)), -np.cos(np.radians(1.0))]),
            "true_normal": np.array([0.0, 0.0, 1.0]), "up": np.array([0.0, 0.0, 1.0])}


def test_contact_changes_and_event_window():
    c = np.array([0, 0, 1, 1, 1, 0], bool)
    assert aw.contact_changes(c) == [2, 5]
    assert aw.event_mask(8, [2], width=1).tolist() == [False, True, True, True, False, False, False, False]


def test_a_bump_at_a_landing_is_all_at_the_contact_instant_and_in_one_joint():
    a = _arrays()
    lines = aw.analyse(a)
    text = "\n".join(lines)
    # the bump's second differences: 4, -8, 4 mm/frame^2 at frames 19-21, all inside +-2 of frame 20
    assert "contact changes at frames [20]" in text
    assert "hold 100 % of the result's error" in text
    joint = next(line for line in lines if line.strip().startswith("l_ankle"))
    assert "(100.0 %)" in joint
    # mean over the 38 interior frames of |a| of the left ankle: (4 + 8 + 4) / 38 mm/frame^2
    assert f"result {16.0 / 38:6.2f}" in joint
    # the metric over 3 joints: 16 / (38 * 3)
    assert f"result {16.0 / 114:.2f}" in lines[0]


def test_gravity_line_angles():
    line = aw.gravity_line(_arrays())
    assert "gravity vs -up 1.00 deg" in line
    assert "ground normal vs the true one 0.00 deg" in line
    assert "gravity vs its own -normal 1.00 deg" in line


def test_relative_arrays_are_pelvis_aligned():
    a = _arrays()
    a["relative"] = np.array(True)
    a["result"] = a["result"] + np.arange(40)[:, None, None] ** 2 * 1e-4   # a common acceleration: no error
    p = aw.aligned(a, "result")
    assert np.allclose(p[:, 0], 0.0)
    assert aw._mean_error(p, aw.aligned(a, "clean")) == pytest.approx(16.0 / 114)


def test_load_of_a_bad_file_is_a_usage_error(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, fps=np.array(60.0))
    with pytest.raises(SystemExit) as exit_info:
        aw.main(["--load", str(bad)])
    assert exit_info.value.code == 2
    assert "not an accel_where --save file" in capsys.readouterr().err


def test_save_file_round_trip(tmp_path, capsys):
    path = tmp_path / "a.npz"
    np.savez(path, **_arrays())
    assert aw.main(["--load", str(path)]) == 0
    out = capsys.readouterr().out
    assert "per joint" in out and "by band" in out and "low-passed at 6 Hz" in out


def test_group_and_window_lines_by_hand():
    a = _arrays()
    groups = {line.split()[0]: line for line in aw.group_lines(a)[1:]}
    # all of the result's error is in the feet; with the start's (zero) error there, none is left
    # the pelvis has none: the ratio stays the result's 16 over Butterworth's 2 + 4 + 2 = 8
    assert "100.0 %, 0.00x" in groups["feet"] and "0.0 %, 2.00x" in groups["pelvis/trunk/head"]
    window = aw.window_lines(a)
    # one clean change (the left foot lands at frame 20); +-0.125 s at 60 Hz = 8 frames: frames 12-28
    assert len(window) == 1 and "frames 12-28" in window[0]
    assert "hold 100 % of the result's error; with the start's error there 0.00x" in window[0]
    assert "l_ankle 8 (start 0) at frame 20" in window[0]
