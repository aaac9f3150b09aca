"""The support-plane study's choices of sole points (problems.contact.support_plane_study):
on resting feet on a known slope every choice recovers the plane, the derived sole points
are where the foot's geometry puts them, and the CLI refuses bad input in one line."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics.body3d.skeleton import FOOT_HEEL_X, FOOT_MTP_X, FOOT_TOE_X
from dynamics.gravity import STANDARD_GRAVITY
from problems.contact.data import ContactData
from problems.contact.support_plane_study import CHOICES, main, sole_points, study

LENGTH = 0.25  # m, heel to toe tip


def _feet_on_slope(normal: np.ndarray, frames: int, rng) -> tuple[ContactData, list[str]]:
    """Two resting feet (the body's 4 sole corners each, 30 cm apart) on the plane n . p = 0,
    each foot's long axis along e1, standing in two places 0.8 m apart (two stances each),
    the motion needing a push of m g except for 4 frames of flight between them."""
    e1 = np.cross([0.0, 1.0, 0.0], normal)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    x_heel, x_toe = FOOT_HEEL_X * LENGTH, 0.5 * (FOOT_MTP_X + FOOT_TOE_X) * LENGTH
    names, corners = [], []
    for foot, y0, lateral in (("l_foot", 0.15, 1.0), ("r_foot", -0.15, -1.0)):
        for end, x, half in (("heel", x_heel, 0.03), ("toe", x_toe, 0.04)):
            for side, sign in (("medial", -1.0), ("lateral", 1.0)):
                names.append(f"{foot}_{end}_{side}")
                corners.append(x * e1 + (y0 + sign * lateral * half) * e2)
    points = np.repeat(np.array(corners)[None], frames, 0) + 0.001 * rng.standard_normal((frames, len(corners), 3))
    points[frames // 2:] += 0.8 * e1  # a jump: the second half of the frames stands 0.8 m further on
    root0 = np.zeros((frames, 6))
    root0[:, 2] = 60.0 * STANDARD_GRAVITY
    root0[frames // 2 - 2:frames // 2 + 2] = 0.0  # in flight: no push
    data = ContactData(np.arange(frames) / 60.0, root0, np.zeros((frames, 6, 3 * len(corners))), points,
                       0.01 * rng.standard_normal(points.shape), 60.0, np.array([0.0, 0.0, 1.0]),
                       np.arange(len(corners)))
    return data, names


def test_every_choice_recovers_a_slope_and_the_sole_points_sit_on_the_foot():
    """Feet at rest on a 3 deg slope across them (1 mm noise; both feet within the 2 cm band of
    the support points from the first round, since one foot's midline points are on a line):
    every choice of sole points within 0.5 deg;
    the midline points are the corner pairs' midpoints; the toe tips lie on the heel->toe
    corner line at the toe tip's distance (FOOT_TOE_X - FOOT_HEEL_X foot lengths from the heel)."""
    rng = np.random.default_rng(5)
    normal = np.array([0.0, np.sin(np.radians(3.0)), np.cos(np.radians(3.0))])
    data, names = _feet_on_slope(normal, 24, rng)
    scores = study(data, names, (normal, 0.0))
    for choice in CHOICES:
        assert scores[choice]["error_deg"] < 0.5, (choice, scores[choice])
    midline = sole_points(data, names, "midline")
    assert np.allclose(midline.points[:, 0], 0.5 * (data.points[:, 0] + data.points[:, 1]))
    tips = sole_points(data, names, "toe_tips")
    heel, tip = data.points[:, names.index("l_foot_heel_medial")], tips.points[:, 2]
    assert np.linalg.norm(tip - heel, axis=1) == pytest.approx((FOOT_TOE_X - FOOT_HEEL_X) * LENGTH, abs=0.01)


def test_cli_refuses_a_directory_as_output(tmp_path, capsys):
    """Bad input: exit 2 with one line on stderr, nothing written."""
    with pytest.raises(SystemExit) as exit_:
        main(["--out", str(tmp_path), "--only", "deepmimic_jump"])
    assert exit_.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_foot_attitudes_read_the_roll_and_pitch_of_a_resting_foot():
    """A foot box at rest on z = 0, rolled 5 deg (left edge up) and pitched 3 deg toe up:
    heel and toe on its bottom's mid-line, mtp and ankle in its mid-plane (as the DeepMimic
    feet are); the file's roll and pitch come back, the ankle is on the plane."""
    from scipy.spatial.transform import Rotation

    from problems.contact.support_plane_study import foot_attitudes
    from problems.mocap.motion import Motion

    rotation = Rotation.from_euler("YX", [-3.0, 5.0], degrees=True).as_matrix()  # pitch toe up, then roll about the long axis
    local = {"l_heel": [-0.05, 0.0, 0.0], "l_toe": [0.13, 0.0, 0.0], "l_mtp": [0.08, 0.0, 0.03],
             "l_ankle": [0.0, 0.0, 0.06]}
    names = tuple(local)
    points = np.array([rotation @ np.array(p) for p in local.values()]) + [0.0, 0.0, 0.005]
    motion = Motion(30.0, (0.0, 0.0, 1.0), "foot", names, np.repeat(points[None], 10, axis=0))
    out = foot_attitudes(motion, (np.array([0.0, 0.0, 1.0]), 0.0))
    assert out["r"] is None and out["l"]["frames"] == 10
    assert out["l"]["roll_deg"] == pytest.approx([5.0, 5.0], abs=0.2)
    assert out["l"]["pitch_deg"] == pytest.approx([3.0, 3.0], abs=1e-6)
    assert out["l"]["ankle_off_plane_mm"] < 1e-9
