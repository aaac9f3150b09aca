"""problems.track.real_video's bad input: an unreadable video or bad counts exit 2 with one
line and nothing written (the vtest run itself: results/track/vtest*, README "Real video")."""

from __future__ import annotations

import pytest

from problems.track.real_video import main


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
    assert len(err) >= 1 and "error" in err[-1].lower(), err
