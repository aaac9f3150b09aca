"""problems.track.real_video's bad input: an unreadable video or bad counts exit 2 with one
line and nothing written (the vtest run itself: results/track/vtest*, README "Real video")."""

from __future__ import annotations

import numpy as np
import pytest

from problems.track.real_video import START_BOX, _his_pixels, main


@pytest.mark.parametrize("extra", [["--video", "{tmp}/none.avi"], ["--video", "{tmp}/bad.avi"],
                                   ["--frames", "1"], ["--particles", "5"], ["--moves", "-1"]])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, extra):
    (tmp_path / "bad.avi").write_bytes(b"not a video")
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as e:
        main(["--out", str(out), *[a.format(tmp=tmp_path) for a in extra]])
    assert e.value.code == 2
    assert not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:"), err


def test_his_pixels_follow_the_start_box_and_refuse_an_empty_first_frame():
    """The window starts on the blob inside the start box and follows it; frame 0 without a
    person in the box is a ValueError (main reports it as follow_error instead of a traceback)."""
    u0, v0, u1, v1 = START_BOX
    masks = [np.zeros((576, 768), bool) for _ in range(3)]
    for k, m in enumerate(masks):
        m[v0 + 10:v1 - 10, u0 + 5 + 2 * k:u1 - 5 + 2 * k] = True
    his, centres = _his_pixels(masks)
    assert centres.shape == (3, 2) and all(h.sum() > 0 for h in his)
    assert np.allclose(np.diff(centres[:, 0]), 2.0, atol=0.51)  # follows the 2 px/frame shift
    with pytest.raises(ValueError):
        _his_pixels([np.zeros((576, 768), bool)])
