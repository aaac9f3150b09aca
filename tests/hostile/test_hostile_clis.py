"""Hostile input through every CLI, in-process (``main(argv)``): the generated broken motion
files (:mod:`hostile_files`) through ``problems.contact``, ``problems.kinematic_fit``,
``problems.smooth``, ``problems.motion`` and ``problems.convert`` (to .trc and .bvh), the
broken keypoint files through ``problems.track``.

No exception escapes ``main`` (zero tracebacks). The task CLIs refuse every case: exit 2,
one ``error: ...`` line on stderr, no output written (a broken file is never a body to
solve). ``problems.motion`` and ``problems.convert`` may also succeed (exit 0) where the file
is valid in format (fps 1e9, coordinates of 1e12 m, one frame: they summarise or convert
it faithfully); when they refuse, it is the same one line and exit 2."""

from __future__ import annotations

import contextlib
import io
import tempfile
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hostile_files import keypoint_cases, motion_cases, write_valid_keypoints, write_valid_motion

CLI_EXAMPLES = 40
SETTINGS = settings(max_examples=CLI_EXAMPLES, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


def _contact(src: Path, out: Path) -> list[str]:
    return [str(src), "--out", str(out), "--quiet"]


def _smooth(src: Path, out: Path) -> list[str]:
    return [str(src), "--out", str(out)]


def _fit(src: Path, out: Path) -> list[str]:
    return [str(src)]


def _convert_trc(src: Path, out: Path) -> list[str]:
    return [str(src), str(out.with_suffix(".trc"))]


def _convert_bvh(src: Path, out: Path) -> list[str]:
    return [str(src), str(out.with_suffix(".bvh"))]


def _track(src: Path, out: Path) -> list[str]:
    return [str(src), "--out", str(out), "--particles", "10", "--frames", "3", "--quiet"]


# CLI -> (module with main, argv builder, exit statuses allowed besides 2, flipped-byte cases)
MOTION_CLIS = {
    "contact": ("problems.contact.estimation", _contact, (), False),
    "kinematic_fit": ("problems.mocap.kinematic_fit", _fit, (), False),
    "smooth": ("problems.smooth.__main__", _smooth, (), False),
    "motion": ("problems.mocap.motion_file", _fit, (0,), True),
    "convert_trc": ("problems.convert", _convert_trc, (0,), True),
    "convert_bvh": ("problems.convert", _convert_bvh, (0,), True),
}


@pytest.fixture(scope="module")
def valid(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("valid")
    return {"motion": write_valid_motion(d / "motion.h5"), "keypoints": write_valid_keypoints(d / "keypoints.h5")}


def run_main(module: str, argv: list[str]) -> tuple[int, str, str]:
    """``module.main(argv)`` with stdout/stderr captured; SystemExit gives its code."""
    import importlib

    main = importlib.import_module(module).main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def check(module: str, build, allowed: tuple[int, ...], case, valid_file: Path) -> None:
    with tempfile.TemporaryDirectory() as d:
        src = case.write(Path(d) / "broken.h5", valid_file)
        out = Path(d) / "out" / "result.h5"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code, stdout, stderr = run_main(module, build(src, out))
        assert "Traceback" not in stderr
        assert not caught, [str(w.message) for w in caught]          # a warning is more lines on stderr
        if code == 2:
            lines = stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: "), stderr
            assert not (Path(d) / "out").exists(), "nothing written on bad input"
        else:
            assert code in allowed, (code, stdout[-500:], stderr[-500:])


@pytest.mark.parametrize("cli", sorted(MOTION_CLIS))
@SETTINGS
@given(data=st.data())
def test_broken_motion_files_through_the_clis(valid, cli, data):
    module, build, allowed, flips = MOTION_CLIS[cli]
    check(module, build, allowed, data.draw(motion_cases(flips), label="case"), valid["motion"])


@SETTINGS
@given(case=keypoint_cases(flips=False))
def test_broken_keypoint_files_through_track(valid, case):
    check("problems.track.cli", _track, (), case, valid["keypoints"])
