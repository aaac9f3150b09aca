"""Item 6's keypoint targets (pelvis-relative <= 40 mm, absolute <= 80 mm) on the committed
keypoint evaluation (``results/track/ead8048/metrics.json``, written by ``python -m
problems.track.evaluation --out results/track/ead8048 --particles 300 --sweep 250 300 1000
--no-video``, seeds 1-3 with ``--occlusion-only --seed S`` in ``seedS/``; running them takes
~15 min, so the tests read the committed numbers). Since e8381bc / ead8048 the MAP path is
refined on the keypoints (``map_refine``); each case also carries the filter's own MAP path's
errors (``filter_*``).

* Complete: the three clips with both priors, no track lost; the particle sweep; the filter
  is fdf42d7's bit for bit (its own MAP path's per-frame errors equal results/track/fdf42d7's).
* The refinement lowers the pelvis-relative error of every case (main, occluded pair, sweep).
* Met: both targets on the OpenSim walk by both priors (AW 31 / 51 mm rel / abs, kinematic
  40 / 42) and by the AW at seed 1 (``seed1/metrics.json``: 31 / 62; walk 41 / 70, turning 42 / 111).
* Occlusion: the walker's error over the occluded second is >= 25 % below the kinematic
  prior's on seeds 0, 1 and 3, not 2 (lower on all four); back under target within a stride
  on seeds 0, 1 and 2, not 3.
* Not met: both targets on the walk and the turning walk; the occlusion criterion (both
  parts) on every seed (strict expected failures with the numbers).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from problems.track.evaluation_report import TARGETS_MM

RESULTS = Path(__file__).resolve().parents[2] / "results" / "track" / "ead8048"
FILTER_ONLY = RESULTS.parent / "fdf42d7"


CLIPS = ("walk", "opensim_walk", "turning_walk")
SWEEP = [250, 300, 1000]


def _cases() -> dict[tuple[str, str], dict]:
    """The main cases by (clip, prior): keypoints, 300 particles (not the occluded walk or
    the sweep's other particle counts)."""
    cases = json.loads((RESULTS / "metrics.json").read_text())["cases"]
    return {(c["clip"], c["prior"]): c for c in cases
            if c["likelihood"] == "keypoints" and c["clip"] in CLIPS and c["particles"] == 300}


def test_committed_keypoint_cases_are_complete_and_kept_their_track() -> None:
    cases = _cases()
    assert set(cases) == {(c, p) for c in CLIPS for p in ("anthropomorphic", "kinematic")}
    assert all(c["status"] == "ok" for c in cases.values())


def test_particle_sweep_and_the_filter_is_fdf42d7s() -> None:
    summary = json.loads((RESULTS / "metrics.json").read_text())
    sweep = summary["sweep"]
    assert [c["particles"] for c in sweep] == SWEEP
    assert all(c["status"] == "ok" and c["clip"] == "walk" and c["prior"] == "anthropomorphic" for c in sweep)
    before = {(c["clip"], c["prior"]): c for c in json.loads((FILTER_ONLY / "metrics.json").read_text())["cases"]}
    for key, case in _cases().items():  # the filter unchanged: its own MAP path scores as at fdf42d7, frame by frame
        assert case["filter_rel_per_frame"] == before[key]["rel_per_frame"], key
        assert case["filter_abs_mm"] == before[key]["abs_mm"] and case["filter_rel_mm"] == before[key]["rel_mm"]


def test_refinement_lowers_the_pelvis_relative_error_of_every_case() -> None:
    summary = json.loads((RESULTS / "metrics.json").read_text())
    cases = list(_cases().values()) + summary["occlusion_cases"] + summary["sweep"]
    assert all(c["rel_mm"] < c["filter_rel_mm"] for c in cases), [(c["clip"], c["rel_mm"]) for c in cases]


def test_the_legs_carry_the_excess_and_the_refinement_lowers_it() -> None:
    """Item 1 of the error split: per case, the legs' share of the pelvis-relative error
    (their per-joint means summed / the joint count) is larger than the upper body's in the
    filter's MAP path, and the refinement lowers it (the upper body's share it lowers less)."""
    for key, case in _cases().items():
        shares = {}
        for which in ("filter_rel_per_joint_mm", "rel_per_joint_mm"):
            per = case[which]
            legs = sum(v for n, v in per.items() if n[:2] in ("l_", "r_") and not n.endswith("shoulder"))
            shares[which] = (legs / len(per), (sum(per.values()) - legs) / len(per))
            assert sum(shares[which]) == pytest.approx(case["rel_mm" if which == "rel_per_joint_mm" else
                                                            "filter_rel_mm"], abs=0.1)
        (legs0, upper0), (legs1, upper1) = shares["filter_rel_per_joint_mm"], shares["rel_per_joint_mm"]
        assert legs0 > 2 * upper0 and legs1 < legs0 and legs0 - legs1 > upper0 - upper1, (key, shares)


def test_both_targets_met_on_the_opensim_walk_by_both_priors() -> None:
    cases, (rel_target, abs_target) = _cases(), TARGETS_MM["keypoints"]
    seed1 = {c["clip"]: c for c in json.loads((RESULTS / "seed1" / "metrics.json").read_text())["cases"]}
    for prior, case in (("anthropomorphic", cases["opensim_walk", "anthropomorphic"]),
                        ("kinematic", cases["opensim_walk", "kinematic"]),
                        ("anthropomorphic seed 1", seed1["opensim_walk"])):
        assert case["rel_mm"] <= rel_target and case["abs_mm"] <= abs_target, (prior, case["rel_mm"], case["abs_mm"])
    assert all(c["rel_mm"] < c["filter_rel_mm"] and c["status"] == "ok" for c in seed1.values())


@pytest.mark.xfail(strict=True, reason="item 6 keypoint targets 40 / 80 mm (rel / abs) not both met on the walk and "
                                       "the turning walk: results/track/ead8048 (300 particles, seed 0) rel / abs mm "
                                       "AW walk 42 / 47, turning 45 / 166; kinematic 44 / 77, 45 / 89 (met on the "
                                       "OpenSim walk: AW 31 / 51, kinematic 40 / 42)")
def test_keypoint_targets() -> None:
    rel_target, abs_target = TARGETS_MM["keypoints"]
    misses = [(k, round(c["rel_mm"]), round(c["abs_mm"])) for k, c in _cases().items()
              if not (c["rel_mm"] <= rel_target and c["abs_mm"] <= abs_target)]
    assert not misses, misses


def _occlusions() -> list[dict]:
    """Occlusion summaries of seeds 0-3 (``metrics.json`` and ``seedS/occlusion.json``)."""
    first = json.loads((RESULTS / "metrics.json").read_text())["occlusion"]
    return [first] + [json.loads((RESULTS / f"seed{s}" / "occlusion.json").read_text()) for s in (1, 2, 3)]


def test_walker_error_over_the_occluded_second_is_25_percent_lower_on_3_of_4_seeds() -> None:
    occ = _occlusions()
    assert [o["pass_25_percent"] for o in occ] == [True, True, False, True]
    assert [o["pass_recovery"] for o in occ] == [True, True, True, False]
    for o in occ:
        assert o["walker"]["rel_mm"] < o["kinematic"]["rel_mm"]  # lower on every seed
        assert o["reduction"] == pytest.approx(1 - o["walker"]["rel_mm"] / o["kinematic"]["rel_mm"])


@pytest.mark.xfail(strict=True, reason="item 6 occlusion criterion (>= 25 % lower over the occluded second AND back "
                                       "under target within a stride) not met on every seed: results/track/ead8048 "
                                       "walker vs kinematic rel mm 53 vs 98 (46 %, back 0.33 s after), 56 vs 101 "
                                       "(45 %, 0.30 s), 84 vs 106 (21 %, 1.03 s), seed 3 66 vs 108 (39 %, 1.73 s)")
def test_occlusion_criterion_on_every_seed() -> None:
    assert all(o["pass_25_percent"] and o["pass_recovery"] for o in _occlusions())
