"""problems.smooth.cli_report on the committed CLI run of the shared jump (results/smooth/*-cli)."""

from pathlib import Path

import numpy as np
import pytest

from problems.mocap.motion_file import read_motion
from problems.smooth.cli_report import main, report
from problems.smooth.metrics import mpjpe_mm, sample

ROOT = Path(__file__).resolve().parents[2]
INPUT = ROOT / "tests" / "data" / "deepmimic_jump.h5"
OUTPUT = ROOT / "results" / "smooth" / "4cbdba1-cli" / "deepmimic_jump" / "deepmimic_jump_smooth.h5"


def test_report_quotes_the_file_status_and_an_independent_mpjpe():
    lines = report(INPUT, OUTPUT)
    assert "status failed" in lines[0] and "120 Hz 213 frames 50 its" in lines[0]
    src, out = read_motion(INPUT), read_motion(OUTPUT)
    k = [list(out.names).index(n) for n in src.names]
    # the 60 Hz input frames are every other 120 Hz output frame
    direct = mpjpe_mm(np.asarray(out.positions)[::2][:, k], np.asarray(src.positions))
    assert np.allclose(sample(np.asarray(out.positions), out.fps, src.t), np.asarray(out.positions)[::2])
    assert f"MPJPE {direct:.1f} mm" in lines[1]
    assert lines[2].startswith("ground: normal ") and "gravity" in lines[2]


def test_not_an_output_is_a_one_line_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([str(INPUT), str(INPUT)])
    assert exc.value.code == 2 and "not a problems.smooth output" in capsys.readouterr().err
