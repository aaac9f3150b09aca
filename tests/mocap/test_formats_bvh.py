"""BVH: forward kinematics (a hand-checked skeleton and the CMU walk's documented facts),
unit and up detection, and the write-read round trip."""

from pathlib import Path

import numpy as np

from problems.mocap.formats.bvh import read_bvh, to_vocabulary, write_bvh
from problems.mocap.formats.common import up_rotation
from problems.mocap.formats.conversion import Options, bvh_to_motion, write_output
from problems.mocap.motion import Motion
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).parents[1] / "data"
CMU = DATA / "formats" / "cmu_12_01_walk.bvh"

TINY = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT LeftUpLeg
\t{
\t\tOFFSET 1 0 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tJOINT LeftLeg
\t\t{
\t\t\tOFFSET 0 -2 0
\t\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\t\tEnd Site
\t\t\t{
\t\t\t\tOFFSET 0 -3 0
\t\t\t}
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0 0 0 0
10 5 0 90 0 0 0 0 90 0 0 0
"""


def test_forward_kinematics_by_hand(tmp_path):
    (tmp_path / "t.bvh").write_text(TINY.replace("\n", "\r\n", 5))  # mixed line endings, as CMU's
    s = read_bvh(tmp_path / "t.bvh")
    assert s.names == ("Hips", "LeftUpLeg", "LeftLeg", "LeftLeg/end") and s.frame_time == 0.5
    np.testing.assert_allclose(s.positions[0], [[0, 0, 0], [1, 0, 0], [1, -2, 0], [1, -5, 0]], atol=1e-12)
    # frame 1: root at (10, 5, 0) turned 90 deg about z (x -> y, y -> -x); the hip turns its
    # child 90 deg about x (y -> z): knee = hip + Rz (Rx (0, -2, 0)) = hip + Rz (0, 0, -2)
    np.testing.assert_allclose(s.positions[1], [[10, 5, 0], [10, 6, 0], [10, 6, -2], [10, 6, -5]], atol=1e-12)


def test_cmu_walk_matches_the_documented_facts():
    s = read_bvh(CMU)
    assert s.positions.shape == (524, 38, 3) and s.frame_time == 0.0083333  # 31 joints + 7 end sites
    hips = s.positions[1:, s.names.index("Hips")]
    assert abs(np.median(hips[:, 1]) - 16.0) < 0.05  # hips median 16.0 units above the floor
    assert abs(hips[-1, 2] - hips[0, 2] - 68.3) < 0.05  # 68.3 units along +Z
    feet = [s.names.index(n) for n in ("LeftToeBase", "RightToeBase", "LeftToeBase/end", "RightToeBase/end")]
    assert -0.02 < s.positions[1:, feet, 1].min() < 0.0  # the floor is y ~ 0 (lowest -0.01 units)


def test_cmu_units_and_up_are_detected():
    m = bvh_to_motion(CMU, Options(frames=slice(1, None)))
    assert "up y, units cmu" in m.source and m.fps == 120.0 and m.n_frames == 523
    pelvis = m.joint("pelvis")
    # hips 0.90 m up; walking 0.89 m/s along +Z of the file, which is -y after new = (x, -z, y)
    assert 0.8 < np.median(pelvis[:, 2]) < 0.95
    speed = (pelvis[-1] - pelvis[0]) / ((m.n_frames - 1) / m.fps)
    assert abs(speed[1] + 0.89) < 0.02 and abs(speed[0]) < 0.1
    names, _ = to_vocabulary(read_bvh(CMU))
    assert {"l_hip", "r_knee", "l_ankle", "r_mtp", "l_toe", "head", "neck", "l_wrist"} <= set(names)


def test_write_read_round_trip_within_a_nanometre(tmp_path):
    for motion in (read_motion(DATA / "opensim_gait2354_walk.h5"), bvh_to_motion(CMU, Options(frames=slice(1, None)))):
        write_output(tmp_path / "m.bvh", motion, Options())
        back = bvh_to_motion(tmp_path / "m.bvh", Options())
        assert back.names == motion.names and back.fps == motion.fps
        assert "up y, units m" in back.source  # detected on the written file
        assert np.abs(back.positions - motion.positions).max() <= 1e-9


def test_writer_refuses_missing_samples(tmp_path):
    P = np.zeros((2, 2, 3))
    P[1, 1] = np.nan
    m = Motion(fps=10, up=(0, 0, 1), source="", names=("pelvis", "l_hip"), positions=P + [[[0, 0, 1], [0, 0.1, 1]]])
    try:
        write_bvh(tmp_path / "x.bvh", m.names, m.positions @ up_rotation("y"), m.fps)
    except ValueError as exc:
        assert "missing samples" in str(exc)
    else:
        raise AssertionError("NaN written to BVH")
    assert not (tmp_path / "x.bvh").exists()
