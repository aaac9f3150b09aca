"""The refinement's ground term measured (``results/track/ground-aa9b721``: aa9b721's 14 kept filter
paths refined again with ``map_refine.refine_path(ground_sd=0.03)``, ``provenance.md``; the
default since ba52bbb, with the AW's pre-swing: ``test_track_keypoint_defaults.py``): the six main
cases stay within both keypoint targets, the absolute error is lower on all
14 cases (the filters' own MAP errors unchanged), and the occlusion criterion holds on seeds 0, 1
and 3 (seed 3 back 0.70 s after the box, 1.20 at aa9b721); seed 2 misses the 25 % (24.9 %)."""

from __future__ import annotations

import json
from pathlib import Path

from problems.track.evaluation import occlusion_summary
from problems.track.evaluation_report import TARGETS_MM

TRACK = Path(__file__).resolve().parents[2] / "results" / "track"
GROUND, BEFORE = TRACK / "ground-aa9b721", TRACK / "aa9b721"
SEED_DIRS = ("", "seed1", "seed2", "seed3")


def _cases(root: Path) -> dict[str, dict]:
    return {str(f.relative_to(root)): json.loads(f.read_text()) for d in SEED_DIRS
            for f in sorted((root / d / "cases").glob("*.json")) if not f.stem.startswith("sweep")}


def test_the_ground_term_lowers_the_absolute_error_of_all_14_cases_and_keeps_the_six() -> None:
    now, before = _cases(GROUND), _cases(BEFORE)
    assert len(now) == 14 and set(now) <= set(before)
    for key, case in now.items():
        assert case["abs_mm"] < before[key]["abs_mm"], key
        assert case["filter_rel_per_frame"] == before[key]["filter_rel_per_frame"], key  # same filter path
    rel_target, abs_target = TARGETS_MM["keypoints"]
    main = [c for k, c in now.items() if "occluded" not in k]
    assert len(main) == 6 and all(c["rel_mm"] <= rel_target and c["abs_mm"] <= abs_target for c in main)


def test_occlusion_criterion_on_seeds_0_1_3_with_the_ground_term() -> None:
    passed = _occlusion_passes(GROUND)
    assert passed == [True, True, False, True], passed


def test_pre_swing_with_the_ground_term_meets_the_occlusion_criterion_on_all_four_seeds() -> None:
    """``results/track/preswing-000bc18/ground`` (``WalkerPrior.pre_swing_s`` 0.1 s, then the ground
    term; measured as options, the defaults since ba52bbb): 55.9 / 46.4 / 52.5 / 55.5 %, back 0.00 /
    0.00 / 0.00 / 0.50 s, the six within both targets; the pre-swing alone (``preswing-000bc18``)
    misses seed 3's recovery (1.27 s)."""
    root = TRACK / "preswing-000bc18"
    rel_target, abs_target = TARGETS_MM["keypoints"]
    for where, expected in ((root / "ground", [True] * 4), (root, [True, True, True, False])):
        passed = _occlusion_passes(where)
        assert passed == expected, (where.name, passed)
        main = [c for k, c in _cases(where).items() if "occluded" not in k]
        assert len(main) == 6 and all(c["rel_mm"] <= rel_target and c["abs_mm"] <= abs_target for c in main)


def _occlusion_passes(where: Path) -> list[bool]:
    """Per occluded seed directory under ``where``: whether the walker meets issue 13's
    occlusion criterion against the kinematic prior (>= 25 % lower over the occluded second
    and back under target within a stride)."""
    passed = []
    for d in SEED_DIRS:
        pair = [json.loads((where / d / "cases" / f"occluded_{p}.json").read_text())
                for p in ("anthropomorphic", "kinematic")]
        summary = occlusion_summary(*pair, (30, 45), 30.0)
        passed.append(summary["pass_25_percent"] and summary["pass_recovery"])
    return passed
