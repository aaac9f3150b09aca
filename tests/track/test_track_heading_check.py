"""problems.track.heading_check: the hip-axis heading, angle wrapping and bad input (the
tracking run itself takes ~30 s and is not repeated here)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.heading_check import hip_heading, main, wrapped_deg

NAMES = ("pelvis", "l_hip", "r_hip")


@pytest.mark.parametrize("heading", [0.0, 0.5, -2.0, 3.0])
def test_hip_heading_is_the_facing_direction(heading: float) -> None:
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left = np.cross([0.0, 0.0, 1.0], forward)
    X = np.stack([np.zeros(3), 0.09 * left + [0, 0, 1.0], -0.09 * left + [0, 0, 1.0]]) + [2.0, -1.0, 0.0]
    assert hip_heading(X, NAMES) == pytest.approx(heading, abs=1e-12)
    assert hip_heading(np.stack([X, X]), NAMES) == pytest.approx([heading] * 2, abs=1e-12)


def test_wrapped_deg() -> None:
    assert wrapped_deg(np.radians([0.0, 190.0, -190.0, 360.0 + 30.0])) == pytest.approx([0.0, -170.0, 170.0, 30.0])


@pytest.mark.parametrize("argv", [["--particles", "5"], ["--frames", "1"], ["--clip", "opensim_walk"], ["--every", "0"],
                                  ["--torso-coupling", "-1"], ["--prior", "kinematic", "--torso-coupling", "100"],
                                  ["--moves", "0"], ["--phases", "0"], ["--anneal-ess", "1"], ["--start-reach", "-1"], ["--image", "nonsense"],
                                  ["--image", "flow_weight=x"], ["--image", "colour=1"]])
def test_bad_input_is_one_line_exit_2(argv, tmp_path, capsys) -> None:
    out = tmp_path / "r.json"
    with pytest.raises(SystemExit) as e:
        main(argv + ["--json", str(out)])
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert not out.exists()


def test_unwritable_json_is_exit_2(tmp_path, capsys) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--json", str(tmp_path)])
    assert e.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_heel_strikes_are_the_downward_crossings_near_the_lowest_height() -> None:
    from problems.track.heading_check import heel_strikes

    t = np.arange(90) / 30.0
    z = 0.05 + 0.1 * np.maximum(np.sin(2 * np.pi * t), 0)  # down from t = 0.5 s of each 1-s cycle
    # z within 3 cm of its lowest value 0.05 where sin <= 0.3, coming down: t > 0.5 - asin(0.3) / 2 pi
    # = 0.452 s, i.e. from frame 14 (0.467 s) of each 30-frame cycle
    assert heel_strikes(z) == [14, 44, 74]
    assert heel_strikes(np.full(10, 0.04)) == []  # always down: no strike within the run


def test_step_split_puts_a_turned_path_s_depth_error_on_the_step_direction() -> None:
    from problems.track.heading_check import step_split

    names = ("pelvis", "l_heel", "r_heel")
    T = 40
    truth = np.zeros((T, 3, 3))
    truth[:, 0] = [[0.02 * k, 0.0, 0.9] for k in range(T)]
    truth[:, 1, 0] = np.where(np.arange(T) < 25, 0.2, 0.8)  # l strikes at 5 (0.2 m) and at 25 (0.8 m)
    truth[:, 1, 1], truth[:, 2, 1] = 0.1, -0.1
    truth[:, 2, 0] = np.where(np.arange(T) < 15, 0.0, 0.5)  # r strikes at 15 (0.5 m)
    a = np.radians(10.0)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    path = (truth - [0.2, 0.1, 0]) @ R.T + [0.2, 0.1, 0]  # turned 10 deg ccw about the first l heel
    strikes = {"map_l_heel": [5, 25], "map_r_heel": [15], "truth_l_heel": [5, 25], "truth_r_heel": [15]}
    camera_R = np.array([[-1.0, 0, 0], [0, 0, -1.0], [0, -1.0, 0]])  # looking along -y: depth = -y
    rows = step_split(path, truth, names, camera_R, strikes)
    assert [r["frame"] for r in rows] == [5, 15, 25]
    assert rows[0]["place_depth_mm"] == pytest.approx(0.0, abs=1e-9)
    step = rows[1]  # r heel at 15: the truth's step (0.3, -0.2) m from the l heel, the MAP's turned 10 deg
    assert step["step_dir_err_deg"] == pytest.approx(10.0, abs=1e-9)
    assert step["step_m"] == pytest.approx(step["truth_step_m"], abs=1e-12)  # a rotation keeps the length
    assert step["step_depth_err_mm"] == pytest.approx(step["from_direction_mm"], abs=1e-9)  # all from the turn
    # its heel's depth error (depth = -y): -(R (0.3, -0.2) - (0.3, -0.2))_y
    assert step["place_depth_mm"] == pytest.approx(-1000 * (np.sin(a) * 0.3 + (np.cos(a) - 1) * -0.2), abs=1e-9)
