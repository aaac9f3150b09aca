"""problems.track.real_video's bad input past the argument checks: an unknown prior, a video of
another frame size, and a vtest-sized video with nobody in the start box (the track refuses it
after the camera was written): exit 2, one line, nothing written."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from problems.track.real_video import IMAGE_SIZE, main


def _video(path, size, n=12):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 10.0, size)
    rng = np.random.default_rng(0)
    base = rng.integers(60, 200, (size[1], size[0], 3), dtype=np.uint8)
    for _ in range(n):
        writer.write(base)
    writer.release()


@pytest.mark.parametrize("case", ["prior", "size", pytest.param("nobody", marks=pytest.mark.slow)])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, case):
    video = tmp_path / "v.mp4"
    _video(video, (320, 240) if case == "size" else IMAGE_SIZE)
    out = tmp_path / "out"
    args = ["--out", str(out), "--video", str(video), "--frames", "2", "--particles", "10"]
    if case == "prior":
        args += ["--prior", "nonsense"]
    try:
        code = main(args)
    except SystemExit as e:
        code = e.code
    assert code == 2
    assert not out.exists()
    err = [line for line in capsys.readouterr().err.strip().splitlines() if line]
    assert len(err) == 1 and err[0].startswith("error:"), err
