"""Issue 12 item 5's contact targets on the corpus clip opensim_gait2354_walk-global (seed 0,
its whole 1.2 s, the smoother's defaults at --rate 60: one 60 Hz stage, one thread), read from
the committed corpus evaluation (``results/smooth/<RUN>/clips/opensim_gait2354_walk-global.json``,
its smoother row; the run's command, code and load are in its ``summary.json`` and
results/README.md "Smoothing"): the one clip with force plates, so the GRF targets per foot
on a world-frame track, which the corpus summary's "worst clip" targets do not show. Before
session 10 this file re-solved the same case (foot_compare.run, 150 iterations: the evaluation's
numbers to every digit; 467 s of the suite under load); ``python -m problems.smooth.foot_compare
--corpus DIR --clip opensim_gait2354_walk-global --seconds 2 --iterations 150`` still prints it.
Targets: per-foot vertical GRF correlation >= 0.8 with the force plates and stance peak
within 20 %; skate <= 3 mm, float <= 3 mm, penetration <= 2 mm against the estimated plane
(sole points), ground within 1 deg and 2 cm of ``/reference/ground``, gravity within 1 deg.
A target not met is a strict xfail with the number the run measured. Also the foot_compare
CLI's bad input (exit 2, one line), its cut, sole depths, skate split and floors."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from problems.mocap.motion_file import read_motion
from problems.smooth import foot_compare
from problems.smooth.corpus import DATA_DIR, build_clip

RESULTS = Path(__file__).resolve().parents[2] / "results" / "smooth"
CASE = "opensim_gait2354_walk-global"


def _row() -> dict:
    """The smoother row of ``CASE`` in the one committed corpus run (the directory of
    ``results/smooth`` with a ``summary.json``); empty when there is not exactly one such run
    (the ``scores`` fixture then fails every target test, rather than the module's collection)."""
    runs = [p for p in RESULTS.iterdir() if (p / "summary.json").is_file()]
    if len(runs) != 1 or not (runs[0] / "clips" / f"{CASE}.json").is_file():
        return {}
    record = json.loads((runs[0] / "clips" / f"{CASE}.json").read_text())
    rows = [r for r in record["rows"] if r["method"] == "smoother"]
    if len(rows) != 1:
        return {}
    return {**rows[0], "code": record["code"], "rate_hz": record["rate_hz"], "seconds": record["seconds"]}


ROW = _row()
NAN = float("nan")
MEASURED = f"measured in the committed corpus run (code {ROW.get('code')})"
SKATE_FLOOR = "the clean clip's own soles skate 6.58 mm (5.45 of it heels passing the 2 cm band: " \
              "results/smooth_feet/a01c0d8/skate_floor.txt)"


@pytest.fixture(scope="module")
def scores() -> dict:
    assert ROW, f"no single corpus run in {RESULTS} with a smoother row of {CASE}"
    assert ROW["rate_hz"] == 60.0 and ROW["seconds"] == 2.0 and ROW["coverage"] == 1.0, ROW
    return ROW


@pytest.mark.parametrize("side", ["left", "right"])
def test_grf_correlation_target(scores, side):
    """r >= 0.8 (met at 822e4d7: 0.96 left, 0.89 right; e826a78 0.96 / 0.97; 53f68c3 0.96 / 0.92; 6b87578 0.93 / 0.88;
    a01c0d8 0.972 / 0.898; 0.79 / 0.53 without the force smoothness)."""
    assert scores[f"grf_corr_{side}"] >= 0.8, scores


@pytest.mark.parametrize("side", ["left", "right"])
def test_grf_stance_peak_target(scores, side):
    """Stance peak within 20 % (met at 822e4d7: 8.4 % left, 7.3 % right; e826a78 6.1 / 2.0 %; 53f68c3, FootTerms.sigma_dforce
    0.5: 7.3 / 7.1 %;
    6b87578 with 1.1 and a8e579c's noisy-foot rule: 23.0 / 21.4 %; a01c0d8: 15.8 / 17.6 %; 84 / 401 %
    without the force smoothness)."""
    assert scores[f"grf_peak_err_{side}_pct"] <= 20.0, scores


def test_penetration_target(scores):
    """Penetration <= 2 mm (met at 822e4d7: 0.38 mm; e826a78 0.48; 53f68c3 0.43; 6b87578 0.40; a01c0d8 0.35)."""
    assert scores["penetration_sole_mm"] <= 2.0, scores


@pytest.mark.xfail(strict=True, reason=f"skate {ROW.get('skate_sole_mm', NAN):.2f} mm, {MEASURED}; {SKATE_FLOOR}")
def test_skate_target(scores):
    assert scores["skate_sole_mm"] <= 3.0, scores


def test_float_target(scores):
    """Float <= 3 mm (met at 822e4d7: 1.02 mm; e826a78 0.84; 53f68c3 0.93; 6b87578 1.18; a01c0d8 1.33; 2.09 without the
    force smoothness)."""
    assert scores["float_sole_mm"] <= 3.0, scores


def test_ground_angle_target(scores):
    """Ground within 1 deg (met at 822e4d7: 0.69 deg; e826a78 0.65; 53f68c3 0.53; 6b87578 0.56; a01c0d8 0.63)."""
    assert scores["ground_angle_deg"] <= 1.0, scores


@pytest.mark.xfail(strict=True, reason=f"ground offset error {ROW.get('ground_offset_mm', NAN):.1f} mm (the sole depth the "
                                       f"kinematic fit estimates from the noisy track), {MEASURED}")
def test_ground_offset_target(scores):
    assert scores["ground_offset_mm"] <= 20.0, scores


def test_gravity_target(scores):
    """Gravity within 1 deg (met at 822e4d7: 0.69 deg; e826a78 0.59; 53f68c3 0.60; 6b87578 0.62; a01c0d8 0.67)."""
    assert scores["gravity_angle_deg"] <= 1.0, scores


def test_the_run_is_of_this_history(scores):
    """The committed run's code revision is a commit of this repository's history (an ancestor
    of HEAD), so its numbers are this code's or an earlier state's named in the run's
    ``summary.json``. No live re-solve replaces it: a 0.5 s cut of the same case costs 47 s CPU
    (60 iterations) and holds no whole right stance (its peak 62.9 % off), measured at 8d9d199
    by foot_compare.run. Skipped outside a git checkout or when a shallow clone lacks the commit."""
    root = RESULTS.parents[1]
    try:
        found = subprocess.run(["git", "-C", str(root), "rev-parse", "--git-dir"], capture_output=True, text=True)
    except OSError:
        pytest.skip("no git")
    if found.returncode != 0:
        pytest.skip("not a git checkout")
    known = subprocess.run(["git", "-C", str(root), "cat-file", "-e", f"{scores['code']}^{{commit}}"],
                           capture_output=True, text=True)
    if known.returncode != 0:
        pytest.skip(f"run code {scores['code']} not in this checkout's history (a shallow clone)")
    check = subprocess.run(["git", "-C", str(root), "merge-base", "--is-ancestor", scores["code"], "HEAD"],
                           capture_output=True, text=True)
    assert check.returncode == 0, f"run code {scores['code']} is not an ancestor of HEAD: {check.stderr.strip()}"


def test_cut_takes_track_reference_and_plates_alike():
    clean = read_motion(DATA_DIR / "opensim_gait2354_walk.h5")
    motion = build_clip(clean, "opensim_gait2354_walk", "global", 0, seconds=None).motion
    short = foot_compare.cut(motion, 0.5)
    n = int(0.5 * motion.fps) + 1
    assert short.n_frames == n and short.reference_positions.shape[0] == n
    assert all(len(v) == n for plate in short.reference_grf.values() for v in plate.values())
    assert np.array_equal(short.positions, motion.positions[:n], equal_nan=True)


@pytest.mark.parametrize("argv", [["--clip", "nope"], ["--clip", "deepmimic_walk", "--seconds", "0"],
                                  ["--clip", "deepmimic_walk", "--slide", "-1"], ["--clip", "deepmimic_walk"],
                                  ["--clip", "deepmimic_walk", "--share-floor", "0"],
                                  ["--clip", "deepmimic_walk", "--dforce", "-1"], [], ["--floors", "--seconds", "0"]])
def test_bad_input_is_one_line_exit_2(argv, capsys, tmp_path):
    """A missing clip, a bad option, and a motion file that is not a corpus clip (the shared
    clip itself has no clean reference) are one-line errors with exit status 2."""
    assert foot_compare.main(["--corpus", str(DATA_DIR)] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error") and "Traceback" not in err


def test_sole_depths_of_the_clean_walk_are_its_foot_box():
    """The DeepMimic heel landmark is the middle of the foot box's bottom-back edge, so the
    clean clip's fitted heel soles sit at it (measured 0.0 mm both sides on the whole corpus
    clip), and the noisy track's fit puts them elsewhere (23.7 / 55.4 mm on the whole clip)."""
    clean = read_motion(DATA_DIR / "deepmimic_walk.h5")
    motion = foot_compare.cut(build_clip(clean, "deepmimic_walk", "global", 0).motion, 1.0)
    depths = foot_compare.sole_depths(motion, clean=True)
    assert set(depths) == {"l_heel", "l_toe", "r_heel", "r_toe"}
    assert abs(depths["l_heel"]) <= 1.0 and abs(depths["r_heel"]) <= 1.0, depths


def test_skate_by_phase_by_hand():
    """A loaded left foot standing still (its force NaN in the last frame: not loaded there) and
    an unloaded right foot gliding 0.1 m per frame 1 cm over the plane, one of its points 5 cm up
    (out of the 2 cm band): the metric 600 mm / 12 pairs = 50 mm, all of it the unloaded pairs'."""
    T, mass = 4, 50.0
    left = np.zeros((T, 2, 3))
    left[..., 2] = 0.005
    right = np.zeros((T, 3, 3))
    right[..., 0] = 0.1 * np.arange(T)[:, None]
    right[..., 2] = [0.01, 0.01, 0.05]
    grf = {"left": np.tile([0.0, 0.0, mass * 9.81], (T, 1)), "right": np.zeros((T, 3))}
    grf["left"][-1] = np.nan
    split = foot_compare.skate_by_phase({"left": left, "right": right}, grf, (np.array([0.0, 0.0, 1.0]), 0.0), mass)
    assert split["left"] == {"loaded_mm": 0.0, "loaded_pairs": 4, "unloaded_mm": 0.0, "unloaded_pairs": 2}
    assert split["right"]["loaded_pairs"] == 0 and math.isnan(split["right"]["loaded_mm"])
    assert split["right"]["unloaded_mm"] == pytest.approx(100.0) and split["right"]["unloaded_pairs"] == 6
    assert split["all"]["mm"] == pytest.approx(50.0) and split["all"]["pairs"] == 12
    assert split["all"]["unloaded_part_mm"] == pytest.approx(50.0)


def test_floors_of_the_clean_walk():
    """The clean clip's own foot scores (``--floors``): against its reference ground they are the
    evaluation's clean row (:func:`problems.smooth.foot_compare.clean_scores`, the same soles);
    its own sole plane and the smoother's start plane on the clean track lie within 1 deg and
    1 cm of the reference (this 0.5 s cut: 0.11 / 0.11 deg, 1.8 / 1.8 mm)."""
    clean = read_motion(DATA_DIR / "deepmimic_walk.h5")
    motion = foot_compare.cut(build_clip(clean, "deepmimic_walk", "global", 0).motion, 0.5)
    floors = foot_compare.floors(motion)
    assert list(floors) == ["reference", "own plane", "start plane"]
    row = foot_compare.clean_scores(motion)
    for key in ("skate_sole_mm", "float_sole_mm", "penetration_sole_mm"):
        assert floors["reference"][key] == pytest.approx(row[key], rel=1e-9, abs=1e-9), key
    assert math.isnan(floors["reference"]["ground_angle_deg"])
    for plane in ("own plane", "start plane"):
        assert floors[plane]["ground_angle_deg"] <= 1.0 and floors[plane]["ground_offset_mm"] <= 10.0, floors
