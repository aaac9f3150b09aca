"""heading_refine: the step-heading refinement of a video MAP path (issue 13 item 6).

Independent check of the search, without the image likelihood (which the video cases
measure): a likelihood that is a Gaussian of each joint's distance to the truth (sd 5 cm)
must bring back turns added at the heel strikes, and leave the truth itself alone."""

from pathlib import Path

import numpy as np

from problems.mocap.motion_file import read_motion
from problems.track.heading_refine import refine_headings, strike_events, turned
from problems.track.priors.body_pose import JOINT_NAMES

WALK = Path(__file__).resolve().parents[1] / "data" / "deepmimic_walk.h5"


class _Distance:
    """log p = -|joints - truth|^2 / (2 sd^2) summed over joints, per frame."""

    def __init__(self, truth: np.ndarray, sd_m: float = 0.05):
        self.truth, self.sd = truth, sd_m

    def log_likelihood(self, frame, joints, names, previous=None):
        return -np.sum((joints - self.truth[frame]) ** 2, axis=(1, 2)) / (2 * self.sd ** 2)


def _truth(frames: int = 70) -> np.ndarray:
    motion = read_motion(WALK)
    names = list(motion.names)
    return np.asarray(motion.positions, float)[:frames, [names.index(n) for n in JOINT_NAMES]]


def test_turn_keeps_the_pivot_and_the_shape():
    path = _truth(10)
    pivot = path[0, JOINT_NAMES.index("l_heel")] * [1.0, 1.0, 0.0]
    out = turned(path, pivot, np.radians([12.0]))[0]
    assert np.allclose(out[..., 2], path[..., 2])
    d_in = np.linalg.norm(path[:, :, None] - path[:, None], axis=-1)
    d_out = np.linalg.norm(out[:, :, None] - out[:, None], axis=-1)
    assert np.allclose(d_in, d_out, atol=1e-12)
    assert np.allclose(turned(pivot[None, None], pivot, np.radians([30.0]))[0], pivot)


def test_turns_added_at_the_strikes_come_back():
    truth = _truth()
    events = strike_events(truth, JOINT_NAMES)
    assert len(events) >= 4  # frame 0 + three strikes in 70 frames of walking
    path = truth.copy()
    added = [7.5, -5.0, 10.0]
    for (frame, heel), turn in zip(events[1:], added):
        path[frame:] = turned(path[frame:], path[frame, JOINT_NAMES.index(heel)] * [1.0, 1.0, 0.0],
                              np.radians([turn]))[0]
    before = np.linalg.norm(path - truth, axis=-1).mean()
    res = refine_headings(path, _Distance(truth), JOINT_NAMES)
    after = np.linalg.norm(res.joints - truth, axis=-1).mean()
    assert before > 0.05 and after < 1e-9, (before, after)
    assert res.turns_deg[0] == 0.0
    assert np.allclose(res.turns_deg[1:4], [-t for t in added])
    assert refine_headings(truth, _Distance(truth), JOINT_NAMES).turns_deg == (0.0,) * len(events)


def test_a_depth_offset_comes_back_with_the_shift_option():
    truth = _truth(40)
    camera = np.array([0.0, -8.0, 1.5])  # a side view: the ray to the path is about +y
    pelvis = JOINT_NAMES.index("pelvis")
    ray = (truth[0, JOINT_NAMES.index("r_heel")] - camera) * [1.0, 1.0, 0.0]
    path = truth + 0.15 * ray / np.linalg.norm(ray)  # 0.15 m farther along the frame-0 ray
    assert abs(np.linalg.norm(path[0, pelvis] - truth[0, pelvis]) - 0.15) < 1e-12
    res = refine_headings(path, _Distance(truth), JOINT_NAMES, shift_span_m=0.3, camera_center=camera)
    assert np.linalg.norm(res.joints - truth, axis=-1).max() < 0.02, np.linalg.norm(res.joints - truth, axis=-1).max()
    assert len(res.shifts_m) == len(res.frames) and res.frames[0] == 0
    assert abs(res.shifts_m[0] + 0.15) < 1e-9 and abs(sum(res.shifts_m) + 0.15) <= 0.05, res.shifts_m  # recorded
    assert refine_headings(path, _Distance(truth), JOINT_NAMES).shifts_m == (0.0,) * len(res.frames)  # no shift: 0


def test_the_shift_needs_the_camera_centre():
    import pytest

    truth = _truth(20)
    with pytest.raises(ValueError, match="camera_center"):
        refine_headings(truth, _Distance(truth), JOINT_NAMES, shift_span_m=0.3)


def test_strikes_survive_a_sinking_body():
    """The lower-heel rule finds a walk's strikes where each heel comes down (heading_check's
    per-heel rule, within 3 frames), and the same strikes on the path sunk by up to 0.4 m after
    frame 35 (the turning walk's fallen AW MAP heels lie at -0.33 m)."""
    from problems.track.heading_check import heel_strikes

    truth = _truth()
    events = strike_events(truth, JOINT_NAMES)
    per_heel = sorted((k, h) for h in ("l_heel", "r_heel") for k in heel_strikes(truth[:, JOINT_NAMES.index(h), 2]))
    assert len(events[1:]) == len(per_heel) >= 3
    for (k, heel), (k_ref, heel_ref) in zip(events[1:], per_heel):
        assert heel == heel_ref and abs(k - k_ref) <= 3, (events, per_heel)
    sunk = truth.copy()
    sunk[35:, :, 2] -= np.linspace(0.0, 0.4, len(truth) - 35)[:, None]
    assert strike_events(sunk, JOINT_NAMES) == events
