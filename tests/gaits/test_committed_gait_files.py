"""Issue 16 item 1 on the committed data: no gait file under results/ says "solved" while
its transcription's own first state is off its stride by more than the judge's gate
(the kneed_free Fig. 4.2 files did, 1.7e-2 / 6.2e-3 / 2.6e-4, until they were re-judged
with ``python -m problems.gaits.gait_regate``)."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest

from problems.gaits.gait_regate import main as regate_main, transcription_error_of
from problems.gaits.judge import TRANSCRIPTION_TOL

RESULTS = Path(__file__).resolve().parents[2] / "results"


def _gait_files() -> list[Path]:
    found = []
    for path in sorted(RESULTS.rglob("*.h5")):
        with h5py.File(path, "r") as f:
            if "status" in f.attrs and "transcription_error" in f.attrs and "x" in f and "control" in f:
                found.append(path)
    return found


def test_no_committed_solved_gait_file_has_an_inexact_transcription():
    files = _gait_files()
    assert len(files) >= 7                                  # kneed (3 + stable search), kneed_free (3)
    solved = []
    for path in files:
        with h5py.File(path, "r") as f:
            if str(f.attrs["status"]) != "solved":
                assert "transcription" in str(f.attrs["reason"]) or f.attrs["reason"], path
                continue
        solved.append(path)
        # measured now with the current simulator, not the attribute written at the time
        error = transcription_error_of(path)
        assert error <= TRANSCRIPTION_TOL, (path, error)
    assert solved


def test_regate_relabels_an_inexact_solved_file_and_keeps_an_exact_one(tmp_path, capsys):
    free = RESULTS / "gaits" / "kneed_free" / "gait_slope_+4.3.h5"
    with h5py.File(free, "r") as f:
        stored = {k: f[k][()] for k in ("x", "x0")}
    inexact = tmp_path / "inexact.h5"
    inexact.write_bytes(free.read_bytes())
    with h5py.File(inexact, "r+") as f:                     # as written before the gate existed
        f.attrs["status"], f.attrs["reason"] = "solved", ""
    assert regate_main([str(inexact)]) == 0
    assert "solved -> failed" in capsys.readouterr().out
    with h5py.File(inexact, "r") as f:
        assert f.attrs["status"] == "failed"
        assert str(f.attrs["reason"]).startswith("transcription re-simulates with error 2.6")
        assert f.attrs["transcription_error"] == pytest.approx(2.61e-4, rel=0.01)
        assert (f["x"][()] == stored["x"]).all() and (f["x0"][()] == stored["x0"]).all()   # nothing else changed
    with pytest.raises(SystemExit) as exc:
        regate_main([str(tmp_path / "missing.h5")])
    assert exc.value.code == 2
