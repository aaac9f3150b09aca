"""Item 6's keypoint targets on the committed evaluation at the session-14 defaults
(``results/track/ba52bbb``: ``run.sh``, ``provenance.md``): the AW's pre-swing 0.1 s
(``pipeline.TRACKING_PRE_SWING_S``) and the refinement's ground term (``map_refine.GROUND_SD``
3 cm). ``python -m problems.track.evaluation --out OUT --particles 300 --sweep 300 --no-video
--keep-paths`` (the six main cases, the occluded pair of seed 0), ``--occlusion-only --seed S``
for seeds 1-3 and the particle sweep (AW, walk) took ~40 min of a shared slot, so the tests read
the committed numbers. The kinematic prior has no pre-swing: its filter is aa9b721's frame for
frame and its refined cases equal ``results/track/ground-aa9b721``'s (the ground term on
aa9b721's kept paths); the AW's cases equal ``results/track/preswing-000bc18/ground``'s, where the
pair was measured as options: a check that only the defaults changed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from problems.track.evaluation import occlusion_summary
from problems.track.evaluation_report import TARGETS_MM

TRACK = Path(__file__).resolve().parents[2] / "results" / "track"
RESULTS = TRACK / "ba52bbb"
BEFORE, GROUND, PRESWING = TRACK / "aa9b721", TRACK / "ground-aa9b721", TRACK / "preswing-000bc18" / "ground"
CLIPS = ("walk", "opensim_walk", "turning_walk")
SEED_DIRS = ("", "seed1", "seed2", "seed3")


def _summary() -> dict:
    return json.loads((RESULTS / "metrics.json").read_text())


def _cases(where: Path = RESULTS) -> dict[str, dict]:
    """Every case file under ``where`` (main, occluded pairs of seeds 0-3, sweep) by relative path."""
    return {str(f.relative_to(where)): json.loads(f.read_text()) for d in SEED_DIRS
            for f in sorted((where / d / "cases").glob("*.json"))}


def _main() -> dict[tuple[str, str], dict]:
    return {(c["clip"], c["prior"]): c for c in _summary()["cases"]
            if c["likelihood"] == "keypoints" and c["clip"] in CLIPS and c["particles"] == 300}


def _met(case: dict) -> bool:
    rel_target, abs_target = TARGETS_MM["keypoints"]
    return case["rel_mm"] <= rel_target and case["abs_mm"] <= abs_target


def test_complete_at_the_defaults_and_no_track_lost() -> None:
    cases = _cases()
    assert len([k for k in cases if "sweep" not in k]) == 14
    assert all(c["status"] == "ok" for c in cases.values())
    assert all(c["pre_swing_s"] == (0.1 if c["prior"] == "anthropomorphic" else None) for c in cases.values())
    assert set(_main()) == {(c, p) for c in CLIPS for p in ("anthropomorphic", "kinematic")}


def test_keypoint_targets_on_all_six() -> None:
    misses = [(k, round(c["rel_mm"], 1), round(c["abs_mm"], 1)) for k, c in _main().items() if not _met(c)]
    assert not misses, misses


def test_the_defaults_reproduce_the_measured_option_frame_by_frame() -> None:
    """No pre-swing in the kinematic prior: its filter MAP path scores per frame as aa9b721's on
    all 7 kinematic cases, and the refinement at the new default gives ground-aa9b721's errors;
    the AW's 7 cases score per frame as preswing-000bc18/ground's (its filters run with
    ``--pre-swing 0.1`` at 000bc18, refined again with ``--ground-sd 0.03``)."""
    now, before, ground, measured = _cases(), _cases(BEFORE), _cases(GROUND), _cases(PRESWING)
    kinematic = [k for k, c in now.items() if c["prior"] == "kinematic"]
    walker = [k for k, c in now.items() if c["prior"] == "anthropomorphic" and "sweep" not in k]
    assert len(kinematic) == 7 and len(walker) == 7
    for key in kinematic:
        assert now[key]["filter_rel_per_frame"] == before[key]["filter_rel_per_frame"], key
        assert now[key]["rel_per_frame"] == pytest.approx(ground[key]["rel_per_frame"], abs=1e-6), key
    for key in walker:
        assert now[key]["filter_rel_per_frame"] == measured[key]["filter_rel_per_frame"], key
        assert now[key]["rel_per_frame"] == pytest.approx(measured[key]["rel_per_frame"], abs=1e-6), key


def test_refinement_lowers_the_pelvis_relative_error_of_every_case() -> None:
    cases = _cases()
    assert all(c["rel_mm"] < c["filter_rel_mm"] for c in cases.values()), {
        k: (c["rel_mm"], c["filter_rel_mm"]) for k, c in cases.items()}


def _occlusions() -> list[dict]:
    out = []
    for d in SEED_DIRS:
        pair = [json.loads((RESULTS / d / "cases" / f"occluded_{p}.json").read_text())
                for p in ("anthropomorphic", "kinematic")]
        out.append(occlusion_summary(*pair, (30, 45), 30.0))
    return out


def test_occlusion_criterion_on_every_seed() -> None:
    """Item 6: over the occluded second the walker's pelvis-relative error >= 25 % below the
    kinematic prior's, and back under both targets within a stride after the box, seeds 0-3."""
    occ = _occlusions()
    committed = [_summary()["occlusion"]] + [json.loads((RESULTS / f"seed{s}" / "occlusion.json").read_text())
                                             for s in (1, 2, 3)]
    for o, c in zip(occ, committed):
        assert o["reduction"] == pytest.approx(c["reduction"]) and o["walker"] == pytest.approx(c["walker"])
    assert all(o["pass_25_percent"] and o["pass_recovery"] for o in occ), [
        (round(100 * o["reduction"], 1), o["walker"]["recovery_s"]) for o in occ]


def test_kept_paths_score_as_the_committed_cases() -> None:
    """``--keep-paths``: each of the 14 cases' refined track and filter MAP path (``paths/``)
    scores frame by frame as its case file (so ``evaluation_refine`` can re-refine them)."""
    from problems.track.priors.body_pose import JOINT_NAMES
    from problems.track.synthetic_clips import joint_errors, make_clip

    clips = {}
    for key, case in _cases().items():
        if "sweep" in key:
            continue
        name = case["clip"]
        clip = clips.setdefault(name, make_clip(name.removesuffix("_occluded"), occlude=name.endswith("_occluded")))
        where = RESULTS / Path(key).parent.parent
        with np.load(where / "paths" / f"{name}_keypoints_{case['prior']}_300_s{case['seed']}.npz") as f:
            smc, refined = f["filter_joints"], f["joints"]
        truth = np.asarray(clip.motion.positions)
        assert joint_errors(refined, JOINT_NAMES, truth, clip.motion.names)[1].tolist() == case["rel_per_frame"], key
        assert joint_errors(smc, JOINT_NAMES, truth, clip.motion.names)[1].tolist() == case["filter_rel_per_frame"]


def test_particle_sweep_at_the_defaults() -> None:
    """The sweep (AW, walk) at the defaults: 250-5000 particles (5000 run in session 15 from a clone
    of ffc096e, ``sweep5000.sh``, after its 250 point equalled this one's), every track kept, within
    both targets, and 5000 particles no better than 300 beyond 2 mm (neither error falls with N)."""
    sweep = _summary()["sweep"]
    assert [c["particles"] for c in sweep] == [250, 300, 500, 1000, 2000, 5000]
    by_n = {c["particles"]: c for c in sweep}
    case = json.loads((RESULTS / "cases" / "sweep_5000.json").read_text())
    assert case["rel_per_frame"] == by_n[5000]["rel_per_frame"]
    for key in ("abs_mm", "rel_mm"):
        assert by_n[5000][key] > by_n[300][key] - 2.0, (key, by_n[5000][key], by_n[300][key])
    assert all(c["status"] == "ok" and c["clip"] == "walk" and c["prior"] == "anthropomorphic"
               and c["pre_swing_s"] == 0.1 for c in sweep)
    assert all(_met(c) for c in sweep), [(c["particles"], round(c["rel_mm"], 1), round(c["abs_mm"], 1)) for c in sweep]
