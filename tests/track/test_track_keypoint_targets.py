"""Item 6's keypoint targets (pelvis-relative <= 40 mm, absolute <= 80 mm) on the committed
keypoint evaluation (``results/track/fdf42d7/metrics.json``, written by ``python -m
problems.track.evaluation --out results/track/fdf42d7 --particles 300 --sweep 250 300 1000
2000 --no-video``, seeds 1-3 with ``--occlusion-only --seed S`` in ``seedS/``; running them
takes ~15 min, so the tests read the committed numbers).

* Complete: the three clips with both priors, no track lost (every walker fallen); the
  particle sweep 250 / 300 / 1000 / 2000 (5000 did not finish in a 19-min window); HEAD's
  keypoint tracker is fdf42d7's bit for bit (``kpcheck_*.json``: per-frame difference 0.0).
* Met: the absolute target by the AW walker on the walk and by the kinematic prior on the
  OpenSim walk.
* Occlusion: the walker's error over the occluded second is >= 25 % below the kinematic
  prior's on seeds 0, 1 and 3, not 2 (lower on all four).
* Not met: both targets on every case; the occlusion criterion with the recovery within a
  stride on every seed (strict expected failures with the numbers).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from problems.track.evaluation_report import TARGETS_MM

RESULTS = Path(__file__).resolve().parents[2] / "results" / "track" / "fdf42d7"


CLIPS = ("walk", "opensim_walk", "turning_walk")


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


def test_particle_sweep_and_heads_tracker_is_the_committed_one() -> None:
    sweep = json.loads((RESULTS / "metrics.json").read_text())["sweep"]
    assert [c["particles"] for c in sweep] == [250, 300, 1000, 2000]
    assert all(c["status"] == "ok" and c["clip"] == "walk" and c["prior"] == "anthropomorphic" for c in sweep)
    for name in ("kpcheck_0b7ee5a.json", "kpcheck_b16b740.json"):
        check = json.loads((RESULTS / name).read_text())
        assert check["max_abs_per_frame_difference_mm"] == 0.0 and check["max_rel_per_frame_difference_mm"] == 0.0
        assert check["log_likelihood"] == check["reference_log_likelihood"]


def test_absolute_target_met_by_the_walker_on_the_walk_and_the_kinematic_prior_on_opensim() -> None:
    cases, abs_target = _cases(), TARGETS_MM["keypoints"][1]
    assert cases["walk", "anthropomorphic"]["abs_mm"] <= abs_target
    assert cases["opensim_walk", "kinematic"]["abs_mm"] <= abs_target


@pytest.mark.xfail(strict=True, reason="item 6 keypoint targets 40 / 80 mm (rel / abs) not both met on any case: "
                                       "results/track/fdf42d7 (300 particles, seed 0) rel / abs mm AW walk 56 / 61, "
                                       "OpenSim 75 / 126, turning 62 / 178; kinematic 55 / 87, 45 / 60, 56 / 98")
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
    for o in occ:
        assert o["walker"]["rel_mm"] < o["kinematic"]["rel_mm"]  # lower on every seed
        assert o["reduction"] == pytest.approx(1 - o["walker"]["rel_mm"] / o["kinematic"]["rel_mm"])


@pytest.mark.xfail(strict=True, reason="item 6 occlusion criterion (>= 25 % lower over the occluded second AND back "
                                       "under target within a stride) not met on every seed: results/track/fdf42d7 "
                                       "walker vs kinematic rel mm 73 vs 114 (36 %, back 1.07 s after), 68 vs 116 "
                                       "(41 %, 1.67 s), 100 vs 117 (15 %, 4.2 s), seed 3 85 vs 128 (33 %, 4.2 s)")
def test_occlusion_criterion_on_every_seed() -> None:
    assert all(o["pass_25_percent"] and o["pass_recovery"] for o in _occlusions())
