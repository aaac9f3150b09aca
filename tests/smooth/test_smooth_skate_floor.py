"""problems.smooth.skate_floor: the split of the skate metric into planted and transit pairs
and the float's hover share, by hand on tiny cases, and its bad input (exit 2, one line); the
clean clips' own floors of issue 12 item 5's foot and ground targets (read from the committed
floor outputs, strict xfails where the truth itself misses a target)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from problems.smooth import metrics, skate_floor

LEVEL = (np.array([0.0, 0.0, 1.0]), 0.0)


def test_skate_split_by_hand():
    """A standing left foot (2 points 1 mm up, sliding 1 mm per frame) and a right foot passing
    1.5 cm over the plane at 0.1 m per frame (transit: its lowest point is above 5 mm), 4
    frames: 6 planted pairs of 1 mm and 6 transit pairs of 100 mm, so the metric is 50.5 mm,
    the transit part 50 mm; with the 1 cm band only the planted pairs are left (1 mm)."""
    T = 4
    left = np.zeros((T, 2, 3))
    left[..., 0] = 0.001 * np.arange(T)[:, None]
    left[..., 2] = 0.001
    right = np.zeros((T, 2, 3))
    right[..., 0] = 0.1 * np.arange(T)[:, None]
    right[..., 2] = 0.015
    s = skate_floor.skate_split([left, right], LEVEL)
    assert s["skate_20"] == pytest.approx(50.5)
    assert s["skate_20"] == pytest.approx(metrics.foot_skate_mm(np.concatenate([left, right], axis=1), LEVEL))
    assert s["planted_mm"] == pytest.approx(1.0) and s["planted_pairs"] == 6
    assert s["transit_mm"] == pytest.approx(100.0) and s["transit_pairs"] == 6
    assert s["transit_part_mm"] == pytest.approx(50.0)
    assert s["skate_10"] == pytest.approx(1.0) and s["skate_5"] == pytest.approx(1.0)


def test_float_split_by_hand():
    """Lowest points 0, 3, 8 and 20 mm up; the last frame is not a contact frame: float
    (0 + 3 + 8) / 3 mm, one of three contact frames over 5 mm, the same mean signed height."""
    points = np.zeros((4, 2, 3))
    points[:, 0, 2] = [0.0, 0.003, 0.008, 0.02]
    points[:, 1, 2] = 0.05
    out = skate_floor.float_split(points, LEVEL, np.array([True, True, True, False]))
    assert out["float_mm"] == pytest.approx(11.0 / 3.0)
    assert out["hover_share"] == pytest.approx(1.0 / 3.0)
    assert out["lowest_mm"] == pytest.approx(11.0 / 3.0)


def test_bad_input_is_one_line_exit_2(tmp_path, capsys):
    assert skate_floor.main(["--corpus", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error")


@pytest.mark.slow
def test_clip_floors_split_the_evaluations_clean_row():
    """On a 0.5 s cut of the corpus DeepMimic walk, the split's ``skate_20`` and ``float_mm`` of
    the sole points are the evaluation's clean-row skate and float
    (:func:`problems.smooth.foot_compare.clean_scores`), and planted + transit pairs are all pairs
    (this cut: all planted)."""
    from problems.mocap.motion_file import read_motion
    from problems.smooth import foot_compare
    from problems.smooth.corpus import DATA_DIR, build_clip

    clean = read_motion(DATA_DIR / "deepmimic_walk.h5")
    motion = foot_compare.cut(build_clip(clean, "deepmimic_walk", "global", 0).motion, 0.5)
    split = skate_floor.clip_floors(motion)
    row = foot_compare.clean_scores(motion)
    assert set(split) == {"soles", "markers"}
    assert split["soles"]["skate_20"] == pytest.approx(row["skate_sole_mm"], rel=1e-9)
    assert split["soles"]["float_mm"] == pytest.approx(row["float_sole_mm"], rel=1e-9)
    s = split["soles"]
    total = sum(s[f"{k}_mm"] * s[f"{k}_pairs"] for k in ("planted", "transit") if s[f"{k}_pairs"])
    assert total / (s["planted_pairs"] + s["transit_pairs"]) == pytest.approx(s["skate_20"], rel=1e-9)


FLOORS = Path(__file__).resolve().parents[2] / "results" / "smooth_feet" / "a01c0d8" / "skate_floor.txt"


def _clean_floor(clip: str, key: str) -> float:
    """The CLEAN clip's own sole-point ``key`` ("skate" or "float", mm) against its true plane,
    from the committed ``python -m problems.smooth.skate_floor --corpus CORPUS`` output (whole
    seed-0 corpus clips; skate_floor.clip_floors re-run on them at 97023ed: the same 3.65 / 6.58 / 14.47 / 1.54 mm
    skate and 4.86 / 2.64 / 0.28 / 1.54 mm float, walk / OpenSim / run / jump). NaN if absent."""
    for line in FLOORS.read_text().splitlines():
        if line.startswith(f"{clip} soles:"):
            found = re.search(rf"\b{key} ([0-9.]+)", line)
            return float(found.group(1)) if found else float("nan")
    return float("nan")


def _floor_case(clip: str, key: str, missed: bool):
    reason = (f"the clean {clip} clip's own soles {key} {_clean_floor(clip, key):.2f} mm against its true plane "
              f"(results/smooth_feet/a01c0d8/skate_floor.txt): the {key} <= 3 mm target is below the truth here")
    return pytest.param(clip, marks=pytest.mark.xfail(strict=True, reason=reason)) if missed else clip


@pytest.mark.parametrize("clip", [_floor_case("deepmimic_jump", "skate", False),
                                  _floor_case("deepmimic_walk", "skate", True),
                                  _floor_case("deepmimic_run", "skate", True),
                                  _floor_case("opensim_gait2354_walk", "skate", True)])
def test_clean_clip_meets_the_skate_target(clip):
    """Issue 12 item 5's skate <= 3 mm on the clean clip's own soles (the floor a smoother
    scored against the truth cannot beat); strict xfail where the truth itself misses it."""
    assert _clean_floor(clip, "skate") <= 3.0


@pytest.mark.parametrize("clip", [_floor_case("deepmimic_jump", "float", False),
                                  _floor_case("deepmimic_walk", "float", True),
                                  _floor_case("deepmimic_run", "float", False),
                                  _floor_case("opensim_gait2354_walk", "float", False)])
def test_clean_clip_meets_the_float_target(clip):
    """Issue 12 item 5's float <= 3 mm on the clean clip's own soles; strict xfail where the
    truth misses it (the DeepMimic walk hovers: 30 % of its contact frames > 5 mm up)."""
    assert _clean_floor(clip, "float") <= 3.0


CLEAN_FLOORS = FLOORS.with_name("clean_floors.txt")
"""``python -m problems.smooth.foot_compare --corpus CORPUS --floors`` (whole seed-0 corpus clips, no
solve): the clean clip's soles against ``/reference/ground`` ("reference"), and the planes a smoother
would find through them: ``sole_plane`` of the clean track's kinematic fit ("own plane") and of its
3 Hz fit, the smoother's start ("start plane")."""
CLEAN_SCORES = {"skate": "skate", "float": "float", "penetration": "penetration", "ground deg": "angle",
                "offset": "offset"}
TARGETS = {"penetration": 2.0, "angle": 1.0, "offset": 20.0}
"""Issue 12 item 5: penetration <= 2 mm, ground within 1 deg and 2 cm."""


def _clean_score(clip: str, plane: str, key: str) -> float:
    """The clean clip's ``key`` (a value of :data:`CLEAN_SCORES`) against ``plane`` from
    :data:`CLEAN_FLOORS`; NaN if absent."""
    head = f"{clip} (global and relative) vs {plane}: "
    for line in CLEAN_FLOORS.read_text().splitlines():
        if line.startswith(head):
            for item in line[len(head):].split(", "):
                name, _, value = item.rpartition(" ")
                if CLEAN_SCORES.get(name) == key:
                    return float(value)
    return float("nan")


def _ground_case(clip: str, plane: str, key: str, missed: bool):
    value = _clean_score(clip, plane, key)
    why = {"reference": "the truth's own soles miss it",
           "own plane": "the plane through the truth's own soles (its kinematic fit) misses it",
           "start plane": "the smoother's START plane (3 Hz fit) on the clean track misses it: a floor of the "
                          "smoother's start, not of the truth"}[plane]
    reason = (f"the clean {clip} clip against its {plane}: {key} {value:.2f} "
              f"(results/smooth_feet/a01c0d8/clean_floors.txt), target {TARGETS[key]:g}: {why}")
    case = (clip, plane, key)
    return pytest.param(*case, marks=pytest.mark.xfail(strict=True, reason=reason)) if missed else case


CLIPS = ("deepmimic_jump", "deepmimic_walk", "deepmimic_run", "opensim_gait2354_walk")


@pytest.mark.parametrize("clip, plane, key", [
    *[_ground_case(c, "reference", "penetration", c == "deepmimic_run") for c in CLIPS],
    *[_ground_case(c, "own plane", "angle", c == "deepmimic_jump") for c in CLIPS],
    *[_ground_case(c, "own plane", "offset", False) for c in CLIPS],
    *[_ground_case(c, "start plane", "angle", False) for c in CLIPS],
    *[_ground_case(c, "start plane", "offset", c == "deepmimic_run") for c in CLIPS]])
def test_clean_clip_meets_the_ground_targets(clip, plane, key):
    """Issue 12 item 5's penetration <= 2 mm (the clean soles against the true plane: the clean
    run's sink 3.94 mm into it, its feet up to 6 cm under the ground in the source) and ground
    within 1 deg / 2 cm (the planes through the clean soles, of the clean fit and of the
    smoother's 3 Hz start fit, against the true plane: the clean jump's own sole plane is 1.11
    deg off; the smoother's start plane on the clean run 26.13 mm, a floor of its start rather
    than of the truth, whose own plane is 14.84 mm off); strict xfail where the clean clip misses it."""
    value = _clean_score(clip, plane, key)
    assert value <= TARGETS[key], value


def test_clean_floors_are_read_for_every_clip():
    """Every clip, plane and key the floor tests read is in the committed file (a missing line
    would read as NaN, which a strict xfail would take for the truth's miss)."""
    for clip in CLIPS:
        for plane in ("reference", "own plane", "start plane"):
            for key in ("skate", "float", "penetration"):
                assert math.isfinite(_clean_score(clip, plane, key)), (clip, plane, key)
            if plane != "reference":
                assert math.isfinite(_clean_score(clip, plane, "angle")), (clip, plane)
                assert math.isfinite(_clean_score(clip, plane, "offset")), (clip, plane)
