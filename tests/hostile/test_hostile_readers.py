"""Hostile input through the readers: every generated broken motion or keypoint file is
either read (a documented success: the file is valid in format) or refused with one
``MotionFileError`` / ``KeypointFileError`` line naming the file; nothing else escapes.

The cases come from :mod:`hostile_files` (hypothesis; a fixed number per test,
derandomized so CI sees the same files every run)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from hostile_files import keypoint_cases, motion_cases, write_valid_keypoints, write_valid_motion
from problems.mocap.keypoints import KeypointFileError, read_keypoints
from problems.mocap.motion_file import MotionFileError, read_motion

READER_EXAMPLES = 150
SETTINGS = settings(max_examples=READER_EXAMPLES, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def valid(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("valid")
    return {"motion": write_valid_motion(d / "motion.h5"), "keypoints": write_valid_keypoints(d / "keypoints.h5")}


def _one_line(error: Exception, path: Path) -> None:
    text = str(error)
    assert text.startswith(f"{path}: ") and "\n" not in text and len(text) < 400, text


@SETTINGS
@given(case=motion_cases())
def test_motion_reader_reads_or_says_why_in_one_line(valid, case):
    with tempfile.TemporaryDirectory() as d:
        path = case.write(Path(d) / "broken.h5", valid["motion"])
        try:
            read_motion(path)
        except MotionFileError as error:
            _one_line(error, path)


@SETTINGS
@given(case=keypoint_cases())
def test_keypoint_reader_reads_or_says_why_in_one_line(valid, case):
    with tempfile.TemporaryDirectory() as d:
        path = case.write(Path(d) / "broken.h5", valid["keypoints"])
        try:
            read_keypoints(path)
        except KeypointFileError as error:
            _one_line(error, path)


def test_the_valid_bases_read(valid):
    """The cases break valid files (guards against strategies that break nothing)."""
    assert read_motion(valid["motion"]).n_frames == 12
    assert read_keypoints(valid["keypoints"]).n_frames == 12
