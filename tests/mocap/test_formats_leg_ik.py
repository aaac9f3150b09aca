"""The Gait2354 leg IK (problems.mocap.formats.leg_ik): exact on markers the model itself
placed, and its fit on the example's walk."""

from pathlib import Path

import numpy as np
import pytest

from problems.mocap.formats import leg_ik
from problems.mocap.formats.common import up_rotation
from problems.mocap.formats.trc import read_trc

WALK = Path(__file__).parents[1] / "data" / "formats" / "subject01_walk1.trc"


def test_recovers_the_pose_that_placed_the_markers():
    """Markers put by the model at random walking-like coordinates, in a rotated world:
    the IK returns the joint centres of those coordinates (to 1e-6 m) and a zero residual."""
    rng = np.random.default_rng(3)
    T = 6
    q = np.zeros((T, leg_ik.N_Q))
    q[:, 0:3] = rng.normal(scale=0.1, size=(T, 3)) + [0.0, 0.0, 0.0]
    q[:, 3:6] = rng.normal(size=(T, 3))
    for o in (6, 12):
        q[:, o:o + 3] = rng.normal(scale=0.25, size=(T, 3))   # hip
        q[:, o + 3] = rng.uniform(-1.1, 0.0, size=T)           # knee flexion
        q[:, o + 4:o + 6] = rng.normal(scale=0.2, size=(T, 2))  # ankle, subtalar
    markers, joints = leg_ik.pose(q)
    labels = [n for body in leg_ik.MARKERS.values() for n in body]
    placed = np.concatenate([markers[b] for b in leg_ik.MARKERS], axis=1)
    placed[2, 0] = np.nan  # a frame missing a marker gives NaN
    got, rms = leg_ik.joint_centres(lambda name: placed[:, labels.index(name)])
    assert rms < 1e-7
    for j in leg_ik.JOINTS:
        assert np.isnan(got[j][2]).all()
        keep = np.arange(T) != 2
        np.testing.assert_allclose(got[j][keep], joints[j][keep], atol=1e-6, err_msg=j)


def test_fits_the_example_walk():
    """On the walk's gait cycle (TRC rows 24-96, the shared h5's frames): marker RMS 8.8 mm
    (the shank and foot markers cannot all be met with 1-DOF knees and ankles), every frame
    solved, and the hip-knee distance follows the knee's coupled translation."""
    walk = read_trc(WALK).rotated(up_rotation("y"))
    cycle = walk.positions[24:97]
    joints, rms = leg_ik.joint_centres(lambda name: cycle[:, walk.labels.index(name)])
    assert rms == pytest.approx(0.0088, abs=3e-4), rms
    assert all(np.isfinite(p).all() for p in joints.values())
    thigh = np.linalg.norm(joints["r_hip"] - joints["r_knee"], axis=1)
    assert 0.452 < thigh.min() and thigh.max() < 0.470  # |y(q)| 0.3953-0.4082 m x 1.14724 over the knee's range


def test_segment_frames_carry_the_markers():
    """Each body's frame from segment_frames maps its marker coordinates onto pose's markers."""
    rng = np.random.default_rng(4)
    q = rng.normal(scale=0.3, size=(3, leg_ik.N_Q))
    markers, _ = leg_ik.pose(q)
    for body, (R, origin) in leg_ik.segment_frames(q).items():
        local = np.array(list(leg_ik.MARKERS[body].values()))
        np.testing.assert_allclose(np.einsum("tij,nj->tni", R, local) + origin[:, None], markers[body], atol=1e-12)


def test_the_examples_ik_held_the_subtalar_angles():
    """A difference from the reference, stated in the module docstring: the example's own IK
    (subject01_walk1_ik.mot) kept the subtalar angles constant (5.17 deg right, 14.95 deg
    left) and the mtp angles at 0 over the trial; leg_ik leaves the subtalar angles free."""
    from problems.mocap.formats.opensim_mot import read_storage
    ik = read_storage(WALK.parent / "subject01_walk1_ik.mot")
    for name, value in (("subtalar_angle_r", 5.1728), ("subtalar_angle_l", 14.9492), ("mtp_angle_r", 0.0), ("mtp_angle_l", 0.0)):
        c = ik.column(name)
        assert np.ptp(c) < 1e-4 and abs(c.mean() - value) < 1e-3, (name, c.min(), c.max())
    assert np.ptp(ik.column("ankle_angle_r")) > 20  # while the ankle moved
