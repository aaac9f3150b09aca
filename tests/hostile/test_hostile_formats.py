"""Hostile input through ``problems.convert``'s other readers: the shared TRC and BVH files
and a COCO / OpenPose keypoint JSON, damaged at the text level by hypothesis (truncated, a
line dropped or repeated, a number replaced by nan / inf / 1e400 / a word / nothing), and
the shared C3D truncated or with bytes flipped (in a subprocess: ezc3d is native code).
Every case converts (exit 0) or is refused with one ``error:`` line (exit 2); no exception
escapes ``main``."""

from __future__ import annotations

import contextlib
import io
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from problems.convert import main

FORMATS = Path(__file__).resolve().parents[1] / "data" / "formats"
TEXT_EXAMPLES = 25
SETTINGS = settings(max_examples=TEXT_EXAMPLES, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
NUMBER = re.compile(r"-?\d+\.?\d*(?:[eE][-+]?\d+)?")
REPLACEMENTS = ("nan", "inf", "-inf", "1e400", "-1e400", "abc", "", "1e308", "0", "-0", "1,5")


def _coco() -> str:
    k = np.zeros((17, 3))
    k[:, 0], k[:, 1], k[:, 2] = np.arange(17) * 10 + 50, np.arange(17) * 5 + 100, 2
    images = [{"id": i, "file_name": f"{i}.jpg", "width": 320, "height": 240} for i in range(3)]
    annotations = [{"image_id": i, "keypoints": (k + [i, 0, 0]).ravel().tolist()} for i in range(3)]
    return json.dumps({"images": images, "annotations": annotations}, indent=0)


def _openpose() -> str:
    k = np.zeros((25, 3))
    k[:, 0], k[:, 1], k[:, 2] = np.arange(25) * 10 + 50, np.arange(25) * 5 + 100, 0.9
    return json.dumps({"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": k.ravel().tolist()}]},
                      indent=0)


# name -> (valid text, file name, extra convert options)
SOURCES = {
    "trc": (lambda: (FORMATS / "subject01_walk1.trc").read_text(), "walk.trc",
            ["--static", str(FORMATS / "subject01_static.trc")]),
    "bvh": (lambda: (FORMATS / "cmu_12_01_walk.bvh").read_text(), "walk.bvh", ["--frames", "::8"]),
    "coco": (_coco, "coco.json", ["--fps", "30"]),
    "openpose": (_openpose, "frame_000000000000_keypoints.json", ["--fps", "30", "--image-size", "640", "480"]),
}


@st.composite
def damage(draw, text: str) -> tuple[str, str]:
    """(description, damaged text)."""
    how = draw(st.sampled_from(["truncate", "drop line", "repeat line", "number", "numbers"]))
    lines = text.splitlines(keepends=True)
    if how == "truncate":
        cut = draw(st.integers(0, len(text) - 1))
        return f"truncated at {cut}", text[:cut]
    if how in ("drop line", "repeat line"):
        k = draw(st.integers(0, min(len(lines) - 1, 80)))     # the headers are in the first lines
        new = lines[:k] + ([] if how == "drop line" else [lines[k], lines[k]]) + lines[k + 1:]
        return f"{how} {k}", "".join(new)
    matches = list(NUMBER.finditer(text[:20000]))
    count = 1 if how == "number" else draw(st.integers(2, 20))
    picks = sorted(set(draw(st.lists(st.integers(0, len(matches) - 1), min_size=count, max_size=count))))
    by = draw(st.sampled_from(REPLACEMENTS))
    out, last = [], 0
    for i in picks:
        m = matches[i]
        out += [text[last:m.start()], by]
        last = m.end()
    return f"{len(picks)} number(s) -> {by!r}", "".join(out) + text[last:]


def _convert(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    return code, err.getvalue()


@pytest.mark.parametrize("source", sorted(SOURCES))
@SETTINGS
@given(data=st.data())
def test_damaged_text_formats_convert_or_are_refused_in_one_line(source, data):
    make, name, options = SOURCES[source]
    what, text = data.draw(damage(make()), label="damage")
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / name
        src.write_text(text)
        out = Path(d) / "out" / "converted.h5"
        code, err = _convert([str(src), str(out), *options])
        assert code in (0, 2), (what, code, err)
        if code == 2:
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: "), (what, err)
            assert not out.exists()


def test_the_undamaged_sources_convert(tmp_path):
    for source, (make, name, options) in SOURCES.items():
        src = tmp_path / name
        src.write_text(make())
        assert _convert([str(src), str(tmp_path / f"{source}.h5"), *options]) == (0, ""), source


C3D_CASES = [("truncated", 0.0), ("truncated", 0.01), ("truncated", 0.3), ("truncated", 0.9),
             ("flipped", 1), ("flipped", 2), ("flipped", 3)]


@pytest.mark.slow
def test_damaged_c3d_converts_or_is_refused_in_one_line(tmp_path):
    data = (FORMATS / "walking2.c3d").read_bytes()
    markerset = str(FORMATS / "walking2_markerset.toml")
    for how, x in C3D_CASES:
        if how == "truncated":
            broken = data[:int(len(data) * x)]
        else:                                   # flip 64 bytes in the header and parameter blocks
            a = bytearray(data)
            for i in np.random.default_rng(x).choice(4096, size=64, replace=False):
                a[i] ^= 0xFF
            broken = bytes(a)
        src = tmp_path / f"{how}_{x}.c3d"
        src.write_bytes(broken)
        out = tmp_path / f"{how}_{x}.h5"
        result = subprocess.run([sys.executable, "-m", "problems.convert", str(src), str(out), "--markerset", markerset,
                                 "--frames", "423:837:5"], capture_output=True, text=True, timeout=300)
        assert result.returncode in (0, 2), (how, x, result.returncode, result.stderr[-2000:])
        if result.returncode == 2:
            lines = result.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: "), (how, x, result.stderr[-2000:])
