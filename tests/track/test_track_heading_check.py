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
