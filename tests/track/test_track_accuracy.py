"""Item 6's accuracy on a short synthetic case, with the targets kept as they are.

* The representation floor (the tracker's body fitted to the 3D truth, ``pose_fit3d``) of
  the shared walk's first second is below the 40 mm pelvis-relative target (measured 31 mm
  over the clip): the target is reachable by the body.
* The tracker (annealed update, kinematic prior, 200 particles, keypoint render of the
  OpenSim walk as ``problems.track.evaluation`` makes it) keeps N_eff above a quarter of N
  on most frames, and beats the bootstrap update (same seed) on pelvis-relative error.
* The 40 / 80 mm keypoint targets are met on that case since the MAP path is refined on
  the keypoints (``map_refine``, ``pipeline.TRACKING_REFINE``): 200 particles, seed 0, 36 / 50
  mm rel / abs (the filter's own MAP path: 45 / 60 at 300 particles, results/track/fdf42d7,
  where this test was a strict expected failure); the bootstrap update 66 / 102. The walker
  prior on that clip: fdf42d7 75 / 126 mm unrefined. All cases: test_track_keypoint_targets.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.evaluation import run_case
from problems.track.synthetic_clips import joint_errors, make_clip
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
def test_keypoint_targets(opensim_cases) -> None:
    annealed, _ = opensim_cases
    target_rel, target_abs = TARGETS_MM["keypoints"]
    assert annealed["rel_mm"] <= target_rel and annealed["abs_mm"] <= target_abs, (annealed["rel_mm"],
                                                                                   annealed["abs_mm"])
