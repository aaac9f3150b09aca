"""Item 6's keypoint targets (pelvis-relative <= 40 mm, absolute <= 80 mm) on the keypoint
evaluation before session 14's defaults (``results/track/aa9b721/metrics.json``, written by ``python -m
problems.track.evaluation --out OUT --particles 300 --sweep 300 --no-video``; ``provenance.md``;
running it took 10 min under load, so the tests read the committed numbers). Since aa9b721 the
MAP-path refinement (``map_refine``) holds the centroid along the viewing ray only weakly
(``DEPTH_SD``); since 987f7a2 it has the lateral balance term (``results/track/51e4676``, whose
occlusion pair at seeds 1-3 was rerun in session 11: ``51e4676/seedS``, same filters, and again
with the depth term: ``aa9b721/seedS``); each
case also carries the filter's own MAP path's errors (``filter_*``). Seed 1's AW main cases
were not rerun with either: they are read from ``results/track/ead8048`` (the refinement
without both terms), labelled as such.

* Complete: the three clips with both priors, no track lost; the particle sweep (250 ... 5000;
  5000 run in session 13 from a clone of 9f983a8, the keypoint tracker unchanged); the filter
  is fdf42d7's bit for bit (its own MAP path's per-frame errors equal results/track/fdf42d7's).
* The refinement lowers the pelvis-relative error of every case (main, occluded pair, sweep).
* Met: both targets on all six cases (rel / abs mm, AW walk 34.5 / 42.3, OpenSim 35.7 / 40.0,
  turning 37.3 / 51.0; kinematic 36.4 / 46.1, 30.3 / 36.8, 38.4 / 52.8); at ead8048, seed 1, the
  AW's on the OpenSim walk (31 / 62). The depth term lowers the absolute error of all six
  against 51e4676 (turning AW 166 -> 51 mm).
* Occlusion, seed 0: the walker's error over the occluded second is 49 % below the kinematic
  prior's (47 vs 92 mm) and under target on the first frame after the box. Seeds 0-3 at
  aa9b721: >= 25 % lower on seeds 0, 1 and 3 (49 / 51 / 24 / 47 %), back within a stride on seeds
  0-2 (0.00 / 0.00 / 0.00 / 1.20 s; at 51e4676 all four: 0.00 / 0.00 / 1.03 / 0.03 s).
* Not met at aa9b721: the occlusion criterion on every seed (seed 2 24 %, seed 3 back after
  1.20 s). Met since session 14's defaults (pre-swing 0.1 s + the refinement's ground term):
  ``results/track/ba52bbb``, ``tests/track/test_track_keypoint_defaults.py``, which also holds
  item 6's keypoint targets at the current defaults; this file is aa9b721's record.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from problems.track.evaluation_report import TARGETS_MM

RESULTS = Path(__file__).resolve().parents[2] / "results" / "track" / "aa9b721"
BALANCE = RESULTS.parent / "51e4676"
SEEDS = RESULTS
"""Where the occlusion pair's seeds 0-3 are read from (``seedS/occlusion.json``, seed 0 from its
``metrics.json``)."""
PREVIOUS = RESULTS.parent / "ead8048"
FILTER_ONLY = RESULTS.parent / "fdf42d7"


CLIPS = ("walk", "opensim_walk", "turning_walk")
SWEEP = [250, 300, 1000, 2000, 5000]


def _summary(where: Path = RESULTS) -> dict:
    return json.loads((where / "metrics.json").read_text())


def _cases(where: Path = RESULTS) -> dict[tuple[str, str], dict]:
    """The main cases by (clip, prior): keypoints, 300 particles (not the occluded walk or
    the sweep's other particle counts)."""
    return {(c["clip"], c["prior"]): c for c in _summary(where)["cases"]
            if c["likelihood"] == "keypoints" and c["clip"] in CLIPS and c["particles"] == 300}


def _met(case: dict) -> bool:
    rel_target, abs_target = TARGETS_MM["keypoints"]
    return case["rel_mm"] <= rel_target and case["abs_mm"] <= abs_target


def test_committed_keypoint_cases_are_complete_and_kept_their_track() -> None:
    cases = _cases()
    assert set(cases) == {(c, p) for c in CLIPS for p in ("anthropomorphic", "kinematic")}
    assert all(c["status"] == "ok" for c in cases.values())


def test_particle_sweep_and_the_filter_is_fdf42d7s() -> None:
    sweep = _summary()["sweep"]
    assert [c["particles"] for c in sweep] == SWEEP
    assert all(c["status"] == "ok" and c["clip"] == "walk" and c["prior"] == "anthropomorphic" for c in sweep)
    before = _cases(FILTER_ONLY)
    for key, case in _cases().items():  # the filter unchanged: its own MAP path scores as at fdf42d7, frame by frame
        assert case["filter_rel_per_frame"] == before[key]["rel_per_frame"], key
        assert case["filter_abs_mm"] == before[key]["abs_mm"] and case["filter_rel_mm"] == before[key]["rel_mm"]
    filter_sweep = {c["particles"]: c for c in _summary(FILTER_ONLY)["sweep"]}  # 250, 300, 1000, 2000
    for case in sweep:
        if case["particles"] in filter_sweep:  # 5000 first run in session 13 (at 9f983a8, the same filter)
            assert case["filter_rel_per_frame"] == filter_sweep[case["particles"]]["rel_per_frame"], case["particles"]


def test_refinement_lowers_the_pelvis_relative_error_of_every_case() -> None:
    summary = _summary()
    cases = list(_cases().values()) + summary["occlusion_cases"] + summary["sweep"]
    assert all(c["rel_mm"] < c["filter_rel_mm"] for c in cases), [(c["clip"], c["rel_mm"]) for c in cases]


def test_the_legs_carry_the_excess_and_the_refinement_lowers_it() -> None:
    """The error split: per case, the legs' share of the pelvis-relative error (their
    per-joint means summed / the joint count) is larger than the upper body's in the filter's
    MAP path, and the refinement lowers it (the upper body's share it lowers less)."""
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


def test_balance_lowers_the_pelvis_relative_error_on_five_of_six_cases() -> None:
    """51e4676 against ead8048 (the same filter, refined without the balance term): rel mm AW
    walk 42.1 -> 34.4, turning 45.3 -> 37.8, kinematic walk 43.8 -> 36.3, OpenSim 39.7 -> 31.3,
    turning 45.2 -> 38.5; the AW OpenSim walk 31.2 -> 31.8 (still met)."""
    now, before = _cases(BALANCE), _cases(PREVIOUS)
    lower = {key for key in now if now[key]["rel_mm"] < before[key]["rel_mm"]}
    assert lower == set(now) - {("opensim_walk", "anthropomorphic")}, sorted(lower)
    assert all(now[key]["filter_rel_per_frame"] == before[key]["filter_rel_per_frame"] for key in now)


def test_depth_term_lowers_the_absolute_error_of_every_case() -> None:
    """aa9b721 against 51e4676 (the same filter, the centroid held along the ray at 47 mm):
    abs mm AW walk 45.2 -> 42.3, OpenSim 52.2 -> 40.0, turning 165.7 -> 51.0; kinematic 76.2 ->
    46.1, 38.9 -> 36.8, 88.7 -> 52.8; rel within 4 mm of before (OpenSim AW 31.8 -> 35.7)."""
    now, before = _cases(), _cases(BALANCE)
    assert set(now) == set(before)
    for key in now:
        assert now[key]["filter_rel_per_frame"] == before[key]["filter_rel_per_frame"], key
        assert now[key]["abs_mm"] < before[key]["abs_mm"], (key, now[key]["abs_mm"], before[key]["abs_mm"])
        assert abs(now[key]["rel_mm"] - before[key]["rel_mm"]) < 4.0, (key, now[key]["rel_mm"], before[key]["rel_mm"])
    turning = ("turning_walk", "anthropomorphic")
    assert before[turning]["abs_mm"] > TARGETS_MM["keypoints"][1] > now[turning]["abs_mm"]  # 166 -> 51 mm


def test_both_targets_met_on_seed_1s_opensim_walk_at_ead8048() -> None:
    seed1 = {c["clip"]: c for c in _summary(PREVIOUS / "seed1")["cases"]}
    assert _met(seed1["opensim_walk"]), (seed1["opensim_walk"]["rel_mm"], seed1["opensim_walk"]["abs_mm"])


def test_pelvis_relative_target_met_on_every_case() -> None:
    rel_target, _ = TARGETS_MM["keypoints"]
    assert all(c["rel_mm"] <= rel_target for c in _cases().values()), {k: c["rel_mm"] for k, c in _cases().items()}


def test_keypoint_targets() -> None:
    misses = [(k, round(c["rel_mm"]), round(c["abs_mm"])) for k, c in _cases().items() if not _met(c)]
    assert not misses, misses


def test_occlusion_seed_0_both_parts() -> None:
    for where in (RESULTS, BALANCE):
        occ = _summary(where)["occlusion"]
        assert occ["pass_25_percent"] and occ["pass_recovery"], (where.name, occ)
        assert occ["reduction"] == pytest.approx(1 - occ["walker"]["rel_mm"] / occ["kinematic"]["rel_mm"])


def _occlusions() -> list[dict]:
    """``SEEDS``' occlusion summaries of seeds 0-3 (``metrics.json`` and ``seedS/occlusion.json``)."""
    first = _summary(SEEDS)["occlusion"]
    return [first] + [json.loads((SEEDS / f"seed{s}" / "occlusion.json").read_text()) for s in (1, 2, 3)]


def test_occlusion_filters_of_seeds_1_to_3_are_ead8048s() -> None:
    """Seeds 1-3 were rerun with aa9b721's refinement only: each occluded case's filter MAP
    path scores per frame exactly as at ead8048, and the refinement lowers its error."""
    for s in (1, 2, 3):
        for prior in ("anthropomorphic", "kinematic"):
            now, before = (json.loads((where / f"seed{s}" / "cases" / f"occluded_{prior}.json").read_text())
                           for where in (SEEDS, PREVIOUS))
            assert now["filter_rel_per_frame"] == before["filter_rel_per_frame"], (s, prior)
            assert now["status"] == "ok" and now["rel_mm"] < now["filter_rel_mm"], (s, prior)


def test_walker_error_over_the_occluded_second_is_25_percent_lower_on_3_of_4_seeds() -> None:
    """aa9b721, seeds 0-3: 49 / 51 / 24 / 47 % lower; back under target 0.00 / 0.00 / 0.00 / 1.20
    s after the box (seed 3 over a stride; at 51e4676 0.00 / 0.00 / 1.03 / 0.03 s)."""
    occ = _occlusions()
    assert [o["pass_25_percent"] for o in occ] == [True, True, False, True]
    assert [o["pass_recovery"] for o in occ] == [True, True, True, False]
    at_51e4676 = [_summary(BALANCE)["occlusion"]] + [
        json.loads((BALANCE / f"seed{s}" / "occlusion.json").read_text()) for s in (1, 2, 3)]
    assert [o["pass_recovery"] for o in at_51e4676] == [True, True, True, True]
    for o in occ:
        assert o["walker"]["rel_mm"] < o["kinematic"]["rel_mm"]  # lower on every seed
        assert o["reduction"] == pytest.approx(1 - o["walker"]["rel_mm"] / o["kinematic"]["rel_mm"])


def _kept(seed: int, prior: str) -> tuple[np.ndarray, np.ndarray]:
    """The occluded walk's kept filter MAP path and refined track of ``seed`` (results/track/aa9b721)."""
    where = SEEDS / f"seed{seed}" if seed else SEEDS
    with np.load(where / "paths" / f"walk_occluded_keypoints_{prior}_300_s{seed}.npz") as f:
        return f["filter_joints"], f["joints"]


def test_kept_paths_are_the_committed_runs_and_show_the_occlusion_misses_causes() -> None:
    """The kept paths (recomputed at 0c7985a, ``provenance.md``) score as the committed cases
    frame by frame; in them (``diagnosis/``): under the box (frames 30-45) the AW MAP's knee
    folds past 170 deg of flexion on seed 2 only (seeds 0, 1, 3: under 100; the truth's largest
    is 78), the kinematic MAP's on every seed (over 150); the refined pelvis is over 70 mm too
    near along the ray over the whole clip on seeds 2 and 3 with both priors (the 1-s keypoint
    body), within 15 mm on seed 0."""
    from problems.track.priors.body_pose import JOINT_NAMES as J
    from problems.track.synthetic_clips import joint_errors, make_clip

    clip = make_clip("walk", occlude=True)
    truth = np.asarray(clip.motion.positions)
    names = list(clip.motion.names)

    def flexion(X: np.ndarray) -> np.ndarray:  # (T,) the larger knee flexion, deg
        out = []
        for side in "lr":
            h, k, a = (X[:, J.index(f"{side}_{j}")] for j in ("hip", "knee", "ankle"))
            cos = np.sum((h - k) * (a - k), -1) / np.linalg.norm(h - k, axis=-1) / np.linalg.norm(a - k, axis=-1)
            out.append(180 - np.degrees(np.arccos(np.clip(cos, -1, 1))))
        return np.maximum(*out)

    pelvis = truth[:, names.index("pelvis")]
    ray = (pelvis - clip.camera.center) / np.linalg.norm(pelvis - clip.camera.center, axis=1, keepdims=True)
    assert flexion(truth[:, [names.index(n) for n in J]]).max() < 80
    for seed in range(4):
        for prior in ("anthropomorphic", "kinematic"):
            where = SEEDS / f"seed{seed}" if seed else SEEDS
            case = json.loads((where / "cases" / f"occluded_{prior}.json").read_text())
            smc, refined = _kept(seed, prior)
            assert joint_errors(refined, J, truth, names)[1].tolist() == case["rel_per_frame"], (seed, prior)
            assert joint_errors(smc, J, truth, names)[1].tolist() == case["filter_rel_per_frame"], (seed, prior)
            fold = flexion(smc)[30:46].max()
            assert (fold > 170 if prior == "anthropomorphic" and seed == 2 else
                    fold > 150 if prior == "kinematic" else fold < 100), (seed, prior, fold)
            depth = 1000 * np.mean(np.einsum("tc,tc->t", refined[:, 0] - pelvis, ray))
            assert (depth < -70 if seed in (2, 3) else abs(depth) < 15 if seed == 0 else True), (seed, prior, depth)
