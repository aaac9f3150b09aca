"""Item 6's accuracy on a short synthetic case, with the targets kept as they are.

* The representation floor (the tracker's body fitted to the 3D truth, ``pose_fit3d``) of
  the shared walk's first second is below the 40 mm pelvis-relative target (measured 31 mm
  over the clip): the target is reachable by the body.
* The tracker (annealed update, kinematic prior, 200 particles, keypoint render of the
  OpenSim walk as ``problems.track.evaluation`` makes it) keeps N_eff above a quarter of N
  on most frames, and beats the bootstrap update (same seed) on pelvis-relative error.
* The 40 / 80 mm keypoint targets themselves are not both met: a strict expected failure
  with the measured numbers (results/track/fdf42d7, 300 particles: 60 / 45 mm abs / rel, the
  absolute target met, the pelvis-relative one not; bit-identical to results/track/04b9567 and
  foot_spacing at 50d13fb, as in results/track/walker_moves at 710a479; before,
  results/track/laplace at 2c430ae: 98 / 55). The walker prior is further off on that clip
  (fdf42d7: 126 / 75 mm; 04b9567: 175 / 106). All cases: test_track_keypoint_targets.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.evaluation import joint_errors, make_clip, run_case
from problems.track.evaluation_report import TARGETS_MM
from problems.track.pose_fit3d import fit_frames
from problems.track.priors.body_pose import JOINT_NAMES, BodyDimensions
from problems.track.priors.similarity import leg_length


def test_representation_floor_is_below_the_target() -> None:
    motion = make_clip("walk").motion
    truth = np.asarray(motion.positions)[:30]
    fit = fit_frames(truth, motion.names, BodyDimensions.for_leg_length(leg_length(motion.subject.height_m)))
    absolute, relative, _ = joint_errors(fit.joints, JOINT_NAMES, truth, motion.names)
    assert relative.mean() < TARGETS_MM["keypoints"][0], relative.mean()
    assert absolute.mean() < TARGETS_MM["keypoints"][1], absolute.mean()


@pytest.fixture(scope="module")
def opensim_cases() -> tuple[dict, dict]:
    clip = make_clip("opensim_walk")
    annealed = run_case(clip, "keypoints", "kinematic", 200, seed=0, tau=-1)
    plain = run_case(clip, "keypoints", "kinematic", 200, seed=0, tau=-1, annealing=None)
    return annealed, plain


@pytest.mark.slow
def test_annealed_filter_keeps_particles_and_beats_the_bootstrap(opensim_cases) -> None:
    annealed, plain = opensim_cases
    assert annealed["ess_median"] > 0.25 * 200, annealed["ess_median"]
    assert annealed["rel_mm"] < plain["rel_mm"], (annealed["rel_mm"], plain["rel_mm"])


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="item 6 keypoint targets 40 / 80 mm not both met: kinematic prior on the "
                                       "OpenSim walk measured 45 / 60 mm rel / abs (300 particles, "
                                       "results/track/fdf42d7): rel 45 > 40")
def test_keypoint_targets(opensim_cases) -> None:
    annealed, _ = opensim_cases
    target_rel, target_abs = TARGETS_MM["keypoints"]
    assert annealed["rel_mm"] <= target_rel and annealed["abs_mm"] <= target_abs, (annealed["rel_mm"],
                                                                                   annealed["abs_mm"])
