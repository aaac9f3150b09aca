"""Item 6's accuracy on a short synthetic case, with the targets kept as they are.

* The representation floor (the tracker's body fitted to the 3D truth, ``pose_fit3d``) of
  the shared walk's first second is below the 40 mm pelvis-relative target (measured 31 mm
  over the clip): the target is reachable by the body.
* The tracker (annealed update, kinematic prior, keypoint render of the OpenSim walk as
  ``problems.track.evaluation`` makes it; a small case: 100 particles, the first 36 frames =
  0.6 s) keeps N_eff above a quarter of N on most frames, and beats the bootstrap update
  (same seed) on pelvis-relative error (measured 33.4 vs 54.7 mm, N_eff median 82).
* The 40 / 80 mm keypoint targets on the whole clips are the committed evaluation's
  (300 particles; met on the OpenSim walk by both priors):
  ``test_track_keypoint_targets.py`` reads them. (This file ran the OpenSim case at 200
  particles over the whole clip, 36 / 50 mm, until session 10: 81 s of the suite.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from problems.track.evaluation import path_file, run_case
from problems.track.evaluation_refine import refine_again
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
def opensim_cases(tmp_path_factory) -> tuple[dict, dict, Path]:
    clip = make_clip("opensim_walk")
    keep = tmp_path_factory.mktemp("paths")
    annealed = run_case(clip, "keypoints", "kinematic", 100, seed=0, tau=-1, n_frames=36, keep_dir=keep)
    plain = run_case(clip, "keypoints", "kinematic", 100, seed=0, tau=-1, annealing=None, n_frames=36)
    return annealed, plain, path_file(keep, clip.name, "keypoints", "kinematic", 100, 0)


@pytest.mark.slow
def test_annealed_filter_keeps_particles_and_beats_the_bootstrap(opensim_cases) -> None:
    annealed, plain, _ = opensim_cases
    assert annealed["ess_median"] > 0.25 * 100, annealed["ess_median"]
    assert annealed["rel_mm"] < plain["rel_mm"], (annealed["rel_mm"], plain["rel_mm"])


@pytest.mark.slow
def test_small_case_meets_the_keypoint_targets(opensim_cases) -> None:
    """The live check of item 6's keypoint targets (same fixture, no extra solve): the annealed
    kinematic tracker on the OpenSim walk's first 0.6 s is within 40 mm pelvis-relative and
    80 mm absolute of the truth."""
    annealed, _, _ = opensim_cases
    rel_target, abs_target = TARGETS_MM["keypoints"]
    assert annealed["rel_mm"] <= rel_target, annealed["rel_mm"]
    assert annealed["abs_mm"] <= abs_target, annealed["abs_mm"]


@pytest.mark.slow
def test_kept_paths_score_as_the_case(opensim_cases) -> None:
    """``run_case(keep_dir=...)`` writes the filter's MAP path and the refined track whose
    errors are the case's ``filter_*`` and main ones (same fixture, no extra solve), and
    ``evaluation_refine.refine_again`` of the kept filter path gives the case's track again
    (also for a case kept without a refinement time: its time is the filter's plus the new one)."""
    annealed, _, kept = opensim_cases
    truth = make_clip("opensim_walk").motion
    with np.load(kept) as f:
        names = tuple(str(n) for n in f["names"])
        for key, prefix in (("joints", ""), ("filter_joints", "filter_")):
            absolute, relative, _ = joint_errors(f[key], names, np.asarray(truth.positions), truth.names)
            assert float(np.mean(absolute)) == annealed[f"{prefix}abs_mm"]
            assert float(np.mean(relative)) == annealed[f"{prefix}rel_mm"]
        again, joints = refine_again(annealed, f["filter_joints"])
        np.testing.assert_array_equal(joints, f["joints"])
        unrefined = {**annealed, "refine_seconds": None}     # a case kept without a refinement time
        timed, _ = refine_again(unrefined, f["filter_joints"])
        assert timed["seconds"] == pytest.approx(float(annealed["seconds"]) + timed["refine_seconds"])
    for key in ("abs_mm", "rel_mm", "abs_per_frame", "rel_per_frame", "rel_per_joint_mm", "filter_rel_mm"):
        assert again[key] == annealed[key], key
