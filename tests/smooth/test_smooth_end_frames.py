"""SmoothOptions.end_frames (problems.smooth.end_frames): frames past the clip's end so that the
forward-difference inverse dynamics covers the last real frames; a measured option, off by default."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from problems.mocap.motion_file import read_motion
from problems.smooth.end_frames import continued, extended_times
from problems.smooth.foot_compare import cut
from problems.smooth.smoother import SmoothOptions, smooth_motion

CLIP = Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5"


def test_end_frames_continue_the_last_pose_at_its_velocity():
    q = np.zeros((3, 7))
    q[:, 0] = [0.0, 0.1, 0.3]                          # a plain coordinate: last step 0.2
    q[:, 3:7] = [[1, 0, 0, 0], [1, 0, 0, 0], [0.8, 0.6, 0, 0]]
    more = continued(q, 2, (3,))
    assert more.shape == (5, 7) and np.array_equal(more[:3], q)
    assert more[3:, 0] == pytest.approx([0.5, 0.7])
    assert np.linalg.norm(more[3:, 3:7], axis=1) == pytest.approx([1.0, 1.0])
    assert more[3, 4] > 0.6                            # the rotation goes on in the same sense
    assert extended_times(np.array([0.0, 0.5, 1.0]), 2, 2.0) == pytest.approx([0, 0.5, 1, 1.5, 2])
    with pytest.raises(ValueError, match="end_frames"):
        SmoothOptions(end_frames=3)


@pytest.mark.slow
def test_with_two_end_frames_every_real_frame_has_its_inverse_dynamics():
    """A short solve (7 frames, few iterations: the plumbing, not the optimum): the result keeps
    the clip's frames and times, and torques, root force and GRF are finite on the last two
    frames too (NaN there without end frames: forward differences)."""
    motion = cut(read_motion(CLIP), 0.2)
    options = replace(SmoothOptions(rate_hz=30.0, threads=1), max_iterations=3, continuation_iterations=2,
                      end_frames=2)
    result = smooth_motion(motion, options)
    assert result.joints.shape[0] == motion.n_frames == len(result.t) == result.q.shape[0]
    assert result.t == pytest.approx(np.arange(motion.n_frames) / 30.0)
    assert result.stages[-1].n_frames == motion.n_frames
    assert np.all(np.isfinite(result.joint_torques)) and np.all(np.isfinite(result.root_force))
    assert np.all(np.isfinite(result.grf["left"])) and np.all(np.isfinite(result.grf["right"]))
