"""Issue 12 item 5's foot targets, measured by the smoother with the load-weighted foot
terms (problems.smooth.foot_terms, default deviations) on one clip: the first second of the
corpus clip deepmimic_walk-global (seed 0), one stage at its 30 Hz, 60 IPOPT iterations,
one thread; as ``python -m problems.smooth.foot_compare --corpus DIR --clip
deepmimic_walk-global`` prints it. Targets: skate <= 3 mm, float <= 3 mm, penetration <= 2
mm against the estimated plane (sole points), ground within 1 deg and 2 cm of
``/reference/ground``, gravity within 1 deg. A target not met is a strict xfail with the
number measured at the commit it names. Also the CLI's bad input (exit 2, one line)."""

from __future__ import annotations

import numpy as np
import pytest

from problems.mocap.motion_file import read_motion
from problems.smooth import foot_compare
from problems.smooth.corpus import DATA_DIR, build_clip
from problems.smooth.foot_terms import FootTerms


@pytest.fixture(scope="module")
def scores() -> dict:
    clean = read_motion(DATA_DIR / "deepmimic_walk.h5")
    motion = foot_compare.cut(build_clip(clean, "deepmimic_walk", "global", 0).motion, 1.0)
    assert motion.n_frames == 31
    values, _, _ = foot_compare.run(motion, FootTerms(), 60)
    return values


MEASURED = "measured at 3263d3e (the smoother's defaults: foot terms slide 0.05 m/s, height 5 mm, tilt prior; at " \
           "758c294 without the foot terms: skate 30.35, float 12.92, penetration 0.32 mm, ground 3.15 deg / 58.9 mm, " \
           "gravity 2.94 deg; the clean clip's own soles: skate 2.66, float 3.05 mm)"


@pytest.mark.slow
def test_penetration_target(scores):
    """Penetration <= 2 mm (met: 0.09 mm at 3263d3e)."""
    assert scores["penetration_sole_mm"] <= 2.0, scores


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=f"skate 10.40 mm, {MEASURED}")
def test_skate_target(scores):
    assert scores["skate_sole_mm"] <= 3.0, scores


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=f"float 3.74 mm, {MEASURED}")
def test_float_target(scores):
    assert scores["float_sole_mm"] <= 3.0, scores


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=f"ground 3.42 deg off, {MEASURED}")
def test_ground_angle_target(scores):
    assert scores["ground_angle_deg"] <= 1.0, scores


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=f"ground offset error 53.0 mm, {MEASURED}")
def test_ground_offset_target(scores):
    assert scores["ground_offset_mm"] <= 20.0, scores


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=f"gravity 3.41 deg off, {MEASURED}")
def test_gravity_target(scores):
    assert scores["gravity_angle_deg"] <= 1.0, scores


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
                                  ["--clip", "deepmimic_walk", "--share-floor", "0"]])
def test_bad_input_is_one_line_exit_2(argv, capsys, tmp_path):
    """A missing clip, a bad option, and a motion file that is not a corpus clip (the shared
    clip itself has no clean reference) are one-line errors with exit status 2."""
    assert foot_compare.main(["--corpus", str(DATA_DIR)] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error") and "Traceback" not in err
