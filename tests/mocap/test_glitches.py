"""Pose-jump detection (problems.mocap.glitches) on synthetic and shared motions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from problems.mocap.glitches import pose_jump_frames
from problems.mocap.motion_file import read_motion

DATA = Path(__file__).resolve().parents[1] / "data"  # copies of the shared motion files (see its README)


def _walker(T=120, fps=60.0, seed=0):
    """Smooth joint trajectories with a sharp single-joint event (a 'heel strike')."""
    rng = np.random.default_rng(seed)
    t = np.arange(T) / fps
    phases = rng.uniform(0, 2 * np.pi, size=(22, 3))
    p = 0.1 * np.sin(2 * np.pi * 1.0 * t[:, None, None] + phases) + np.array([1.2, 0.0, 0.9]) * t[:, None, None]
    p[60:, 5, 2] -= 0.03 * (1 - np.exp(-(t[60:] - t[60]) * 40))   # one joint decelerates hard
    return p, fps


def test_a_whole_pose_jump_is_flagged_and_a_single_joint_event_is_not():
    p, fps = _walker()
    assert not pose_jump_frames(p, fps).any()
    jumped = p.copy()
    jumped[80:] += np.random.default_rng(1).normal(scale=0.03, size=(22, 3))   # every joint jumps
    flags = pose_jump_frames(jumped, fps)
    assert np.flatnonzero(flags).tolist() == [79, 80]


def test_missing_joints_and_frames_are_tolerated():
    p, fps = _walker()
    p[10:14] = np.nan
    p[:, 3] = np.nan
    flags = pose_jump_frames(p, fps)
    assert flags.shape == (len(p),) and not flags.any()


@pytest.mark.parametrize("name, half_cycle", [("deepmimic_walk", 19), ("deepmimic_run", 12)])
def test_the_seams_of_the_looped_clips_are_found(name, half_cycle):
    """The DeepMimic clips repeat a half cycle and its mirror image (data README): the
    flags come in pairs, one pair per half cycle."""
    motion = read_motion(DATA / f"{name}.h5")
    flagged = np.flatnonzero(pose_jump_frames(motion.positions, motion.fps))
    assert len(flagged) >= 8
    pair_starts = flagged[::2]
    assert np.all(flagged[1::2] - pair_starts[: len(flagged[1::2])] == 1)
    assert set(np.diff(pair_starts)) <= {half_cycle - 1, half_cycle, half_cycle + 1}


@pytest.mark.parametrize("name", ["deepmimic_jump", "opensim_gait2354_walk"])
def test_clean_recordings_have_no_pose_jumps(name):
    motion = read_motion(DATA / f"{name}.h5")
    assert not pose_jump_frames(motion.positions, motion.fps).any()
